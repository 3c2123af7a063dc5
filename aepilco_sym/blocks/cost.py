"""Saturating cost c = 1 - exp(-d^2 / (2 sigma_c^2)) (paper Eq. 3) under a Gaussian state.

d^2 = (x - z)^T Q (x - z) with Q = Cc^T Cc, Cc (K, D). For x ~ N(m, S) and r = Cc (m - z),
Sylvester's identity keeps every factorisation K x K and SPD:

    E[exp(-d^2 / (2 w^2))] = |G_w|^-1/2 exp(-r^T (w^2 G_w)^-1 r / 2),  G_w = I + Cc S Cc^T / w^2,

equal to PILCO's det(I + SW)^-1/2 exp(-(m-z)^T W (I+SW)^-1 (m-z) / 2) with W = Q / w^2.
Several widths are averaged; Var[c] is exact for the average: products of two exponentials
are one exponential with 1/w^2 = 1/w_k^2 + 1/w_l^2.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import casadi as ca

from .linalg import spd_inv_logdet


def _expect_exp(m, S, Cc, z, w2):
    """E[exp(-d^2/(2 w2))] and S^-1 Cov[x, exp(-d^2/(2 w2))] (D,)."""
    K = Cc.shape[0]
    r = Cc @ (m - z)
    Ginv, ldG = spd_inv_logdet(K)(ca.DM.eye(K) + Cc @ S @ Cc.T / w2)
    a = Ginv @ r / w2
    e = ca.exp(-ldG / 2 - r.T @ a / 2)
    return e, -(Cc.T @ a) * e


def saturating_cost_moments(m, S, Cc, z, widths: Sequence[float]):
    """E[c] (1,), Var[c] (1,) and C = S^-1 Cov[x, c] (D,) for x ~ N(m (D,), S (D,D))."""
    w2 = [float(w) ** 2 for w in widths]
    n = len(w2)
    ee, cc = zip(*[_expect_exp(m, S, Cc, z, v) for v in w2], strict=True)
    Ec = 1 - sum(ee) / n
    C = -sum(cc) / n
    second = 0
    for k in range(n):
        for l in range(n):
            e2, _ = _expect_exp(m, S, Cc, z, 1.0 / (1.0 / w2[k] + 1.0 / w2[l]))
            second += e2
    Vc = ca.fmax(second / n**2 - (1 - Ec) ** 2, 0)  # clip round-off below zero
    return Ec, Vc, C


@cache
def saturating_cost_function(D: int, K: int, widths: tuple[float, ...]) -> ca.Function:
    """Function ``saturating_cost(m (D,), S (D,D), Cc (K,D), z (D,)) -> (Ec, Vc, C (D,))``, SX."""
    m, S = ca.SX.sym("m", D), ca.SX.sym("S", D, D)
    Cc, z = ca.SX.sym("Cc", K, D), ca.SX.sym("z", D)
    Ec, Vc, C = saturating_cost_moments(m, S, Cc, z, widths)
    return ca.Function(
        "saturating_cost", [m, S, Cc, z], [Ec, Vc, C], ["m", "S", "Cc", "z"], ["Ec", "Vc", "C"]
    )
