"""The dynamics GP as a user-facing object: fit, predict, and moments at a Gaussian input.

Training is numeric (gp_train.py: marginal likelihood with exact gradients, penalties, a
noise floor, warm starts; FITC once N exceeds the number of inducing inputs). Prediction at a
Gaussian input goes through the symbolic block gp_moments.py, so it is the same code path the
objective differentiates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import gp_train
from .gp_moments import gp_moments_function
from .validate import as_array, as_covariance


@dataclass(frozen=True)
class GaussianProcess:
    """Independent SE-ARD GPs, one per output (full GP, or FITC with inducing inputs).

    X (N, D) the points the moments are taken over (training inputs, or FITC inducing
    inputs), beta (N, E), iK (E, N, N), hyp (D+2, E); ``sparse`` says which.
    """

    X: np.ndarray
    beta: np.ndarray
    iK: np.ndarray
    hyp: np.ndarray
    sparse: bool = False

    @property
    def D(self) -> int:
        return self.X.shape[1]

    @property
    def E(self) -> int:
        return self.beta.shape[1]

    @property
    def N(self) -> int:
        return self.X.shape[0]

    def iK_stacked(self) -> np.ndarray:
        """iK as (N, N*E), the blocks side by side (the layout of the graphs' iK input)."""
        return np.concatenate(list(self.iK), axis=1)

    def predict(self, Xstar) -> tuple[np.ndarray, np.ndarray]:
        """Latent posterior at deterministic inputs: mean (k, E), variance (k, E)."""
        Xstar = as_array(np.atleast_2d(Xstar), "Xstar", (None, self.D))
        return gp_train.predict(self.X, self.beta, self.iK, self.hyp, Xstar)

    def predict_moments(self, m, S) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Moments of f(x) for x ~ N(m (D,), S (D,D)): mean (E,), cov (E,E), io_cov (D,E).

        cov is the covariance of the latent f (no observation noise); io_cov = Cov[x, f(x)].
        """
        m = as_array(m, "m", (self.D,))
        S = as_covariance(S, "S", self.D)
        f = gp_moments_function(self.N, self.D, self.E, True)
        M, Sy, C = f(m, S, self.X, self.beta, self.hyp, self.iK_stacked())
        return np.array(M).ravel(), np.array(Sy), S @ np.array(C)


def fit_gp(X, Y, *, seed: int = 0, hyp0=None, n_inducing: int | None = None,
           settings: gp_train.GPTrainSettings | None = None, Xu0=None) -> GaussianProcess:
    """Train a GP on X (n, D), Y (n, E). FITC with ``n_inducing`` inputs when n exceeds it.

    ``hyp0`` (D+2, E) warm-starts the optimiser (e.g. the previous trial's fit); ``Xu0``
    (n_inducing, D) warm-starts the FITC inducing inputs.
    """
    X = as_array(X, "X", (None, None))
    Y = as_array(np.asarray(Y, float).reshape(len(Y), -1) if np.ndim(Y) == 1 else Y, "Y",
                 (X.shape[0], None))
    rng = np.random.default_rng(seed)
    if n_inducing is not None and X.shape[0] > n_inducing:
        hyp, Xu = gp_train.train_fitc(X, Y, n_inducing, hyp0=hyp0, Xu0=Xu0,
                                      settings=settings, rng=rng)
        beta, iK = gp_train.precompute_fitc(X, Y, Xu, hyp, settings)
        return GaussianProcess(Xu, beta, iK, hyp, sparse=True)
    hyp = gp_train.train_full(X, Y, hyp0=hyp0, settings=settings, rng=rng)
    return gp_from_hyp(X, Y, hyp)


def gp_from_hyp(X, Y, hyp) -> GaussianProcess:
    """Full GP at given hyperparameters hyp (D+2, E) (no training)."""
    X = as_array(X, "X", (None, None))
    Y = as_array(Y, "Y", (X.shape[0], None))
    hyp = as_array(hyp, "log_hyp", (X.shape[1] + 2, Y.shape[1]))
    beta, iK = gp_train.precompute_full(X, Y, hyp)
    return GaussianProcess(X, beta, iK, hyp, sparse=False)


