"""Latent GP posterior at deterministic inputs (full GP or FITC weights)."""

from __future__ import annotations

import math

import numpy as np

from ..util.validate import as_array
from .se import check_hyp, se_kernel


def predict(X, beta, iK, hyp, Xstar):
    """Latent GP posterior at deterministic inputs Xstar (k, D).

    X (n, D): training inputs (full GP) or inducing inputs Xu (FITC); beta (n, E); iK
    (E, n, n). Returns mean (k, E) = k_a(x, X) beta_a and var (k, E) = sf_a^2 -
    k_a(x, X) iK_a k_a(X, x), clipped at 0 against round-off.
    """
    X = as_array(X, "X", ("n", "D"))
    n, D = X.shape
    beta = as_array(beta, "beta", (n, "E"))
    E = beta.shape[1]
    iK = as_array(iK, "iK", (E, n, n))
    hyp = check_hyp(hyp, D, E)
    Xstar = np.asarray(Xstar, dtype=float)
    if Xstar.ndim == 2 and Xstar.shape[0] == 0 and Xstar.shape[1] == D:
        return np.zeros((0, E)), np.zeros((0, E))
    Xstar = as_array(Xstar, "Xstar", ("k", D))
    k = Xstar.shape[0]
    mean = np.empty((k, E))
    var = np.empty((k, E))
    for a in range(E):
        ell = np.exp(hyp[:D, a])
        sf2 = math.exp(2 * hyp[D, a])
        Ks = se_kernel(Xstar, X, ell, sf2)
        mean[:, a] = Ks @ beta[:, a]
        var[:, a] = sf2 - np.einsum("ij,ij->i", Ks @ iK[a], Ks)
    return mean, np.maximum(var, 0.0)
