"""The dynamics GP as a user-facing object: fit, predict, and moments at a Gaussian input.

Training is numeric (full.py and fitc.py: marginal likelihood with exact gradients, curb
penalties and a noise floor (curbs.py), warm starts; FITC once N exceeds the number of inducing
inputs). Prediction at a Gaussian input goes through the symbolic block blocks/gp_moments.py,
so it is the same code path the objective differentiates.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from threadpoolctl import threadpool_limits

from ..blocks.gp_moments import gp_moments_function
from ..util.validate import as_array, as_covariance
from .fitc import precompute_fitc, train_fitc
from .full import precompute_full, train_full
from .predict import predict
from .settings import GPTrainSettings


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
    #: objective evaluations the training made (fit_gp); None: built at given hyperparameters
    train_evals: int | None = None

    @property
    def D(self) -> int:
        return self.X.shape[1]

    @property
    def E(self) -> int:
        return self.beta.shape[1]

    @property
    def N(self) -> int:
        return self.X.shape[0]

    @property
    def noise_variances(self) -> np.ndarray:
        """sn_a^2 (E,), the noise variance of each output."""
        return np.exp(2 * np.asarray(self.hyp)[self.D + 1])

    def iK_stacked(self) -> np.ndarray:
        """iK as (N, N*E), the blocks side by side (the layout of the graphs' iK input)."""
        return np.concatenate(list(self.iK), axis=1)

    def predict(self, Xstar) -> tuple[np.ndarray, np.ndarray]:
        """Latent posterior at deterministic inputs: mean (k, E), variance (k, E)."""
        Xstar = as_array(np.atleast_2d(Xstar), "Xstar", ("k", self.D))
        return predict(self.X, self.beta, self.iK, self.hyp, Xstar)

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
           settings: GPTrainSettings | None = None, Xu0=None) -> GaussianProcess:
    """Train a GP on X (n, D), Y (n, E). FITC with ``n_inducing`` inputs when n exceeds it.

    ``hyp0`` (D+2, E) warm-starts the optimiser (e.g. the previous trial's fit); ``Xu0``
    (n_inducing, D) warm-starts the FITC inducing inputs.
    """
    X = as_array(X, "X", ("n", "D"))
    Y = as_array(np.asarray(Y, float).reshape(len(Y), -1) if np.ndim(Y) == 1 else Y, "Y",
                 (X.shape[0], "E"))
    rng = np.random.default_rng(seed)
    stats = {"evals": 0}
    if n_inducing is not None and X.shape[0] > n_inducing:
        hyp, Xu = train_fitc(X, Y, n_inducing, hyp0=hyp0, Xu0=Xu0, settings=settings, rng=rng,
                             stats=stats)
        gp = fitc_from_hyp(X, Y, Xu, hyp, settings)
    else:
        gp = gp_from_hyp(X, Y, train_full(X, Y, hyp0=hyp0, settings=settings, rng=rng,
                                          stats=stats))
    return replace(gp, train_evals=stats["evals"])


def gp_from_hyp(X, Y, hyp) -> GaussianProcess:
    """Full GP at given hyperparameters hyp (D+2, E) (no training)."""
    X = as_array(X, "X", ("n", "D"))
    Y = as_array(Y, "Y", (X.shape[0], "E"))
    hyp = as_array(hyp, "log_hyp", (X.shape[1] + 2, Y.shape[1]))
    with threadpool_limits(1):  # LAPACK rounds differently with each thread count
        beta, iK = precompute_full(X, Y, hyp)
    return GaussianProcess(X, beta, iK, hyp, sparse=False)


def fitc_from_hyp(X, Y, Xu, hyp, settings: GPTrainSettings | None = None) -> GaussianProcess:
    """FITC GP on data X (n, D), Y (n, E) at given inducing inputs Xu (Mu, D) and
    hyperparameters hyp (D+2, E) (no training); ``settings`` gives the Kuu jitter."""
    with threadpool_limits(1):  # LAPACK rounds differently with each thread count
        beta, iK = precompute_fitc(X, Y, Xu, hyp, settings)
    return GaussianProcess(np.asarray(Xu, float), beta, iK, np.asarray(hyp, float),
                           sparse=True)


