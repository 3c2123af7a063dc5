"""The full GP: negative log marginal likelihood with its exact gradient, hyperparameter
training by L-BFGS-B, and the prediction weights beta, iK.

Per output a, K_y = K + sn^2 I, zero mean; the log-determinant is 2 sum log diag L of the
Cholesky factor. Cost O(N^3) per evaluation. The E outputs train side by side on
$AEPILCO_THREADS threads (outputs.py), with the same numbers on any thread count.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import cho_solve
from scipy.linalg.lapack import dpotri

from ..util.tracker import BestTracker
from ..util.validate import as_array
from .curbs import clip_to, default_hyp, hyp_bounds, penalty, run_lbfgsb
from .outputs import OutputThreads
from .se import LOG_2PI, CholeskyError, check_hyp, check_xy, chol, log_std, se_kernel
from .settings import GPTrainSettings, check_settings


def _nlml_full_core(hyp_a: np.ndarray, X: np.ndarray, y: np.ndarray):
    """Full-GP NLML and gradient (no penalties). Raises CholeskyError."""
    N, D = X.shape
    ell = np.exp(hyp_a[:D])
    sf2 = math.exp(2.0 * hyp_a[D])
    sn2 = math.exp(2.0 * hyp_a[D + 1])
    K = se_kernel(X, X, ell, sf2)
    Ky = K.copy()
    Ky[np.diag_indices(N)] += sn2
    L = chol(Ky)
    alpha = cho_solve((L, True), y)
    Ki, info = dpotri(L, lower=1)
    if info != 0:
        raise CholeskyError(f"dpotri failed (info={info})")
    Ki = np.tril(Ki) + np.tril(Ki, -1).T
    val = 0.5 * float(y @ alpha) + float(np.sum(np.log(np.diag(L)))) + 0.5 * N * LOG_2PI
    # d nlml = 0.5 tr(W dK_y), W = K_y^-1 - alpha alpha^T
    W = Ki - np.outer(alpha, alpha)
    A = W * K
    r = A.sum(1)
    AX = A @ X
    g = np.empty(D + 2)
    g[:D] = ((X * X * r[:, None]).sum(0) - (X * AX).sum(0)) / ell**2
    g[D] = float(r.sum())
    g[D + 1] = sn2 * float(np.trace(W))
    return val, g


def neg_log_marglik(hyp_a, X, y, settings: GPTrainSettings | None = None):
    """Full-GP negative log marginal likelihood of ONE output, including the curb penalties.

    Parameters: hyp_a (D+2,) = [log ell (D), log sf, log sn]; X (N, D); y (N,).
    Returns (value, gradient (D+2,)). The noise floor is not applied here (it is a bound of the
    optimiser). Raises ValueError on bad input or if K_y is not numerically positive definite.
    """
    s = check_settings(settings)
    X = as_array(X, "X", ("N", "D"))
    N, D = X.shape
    y, hyp_a = as_array(y, "y", (N,)), as_array(hyp_a, "hyp_a", (D + 2,))
    try:
        val, g = _nlml_full_core(hyp_a, X, y)
    except CholeskyError as exc:
        raise ValueError(f"K_y not positive definite at hyp_a={hyp_a.tolist()}: {exc}") from None
    pv, pg = penalty(hyp_a, log_std(X), s)
    return val + pv, g + pg


def train_full(X, Y, hyp0=None, settings: GPTrainSettings | None = None, rng=None,
               stats: dict | None = None) -> np.ndarray:
    """Train the hyperparameters of E independent full GPs by L-BFGS-B (analytic gradients).

    X (N, D), Y (N, E); hyp0 (D+2, E) warm start (e.g. the previous trial's fit; clipped into
    the box, in particular onto the noise floor) or None for the default init (length-scales =
    std of X, sf = std of y, sn = sf/10). rng: numpy Generator / seed / None, used only for
    restarts. Returns hyp (D+2, E): per output the best point evaluated, so never worse than
    the start. Raises ValueError if K_y is not positive definite at the start. ``stats`` (a
    dict) gets ``evals`` increased by the NLML evaluations made (all outputs and restarts).
    """
    s = check_settings(settings)
    X, Y = check_xy(X, Y)
    N, D = X.shape
    E = Y.shape[1]
    start = default_hyp(X, Y, s) if hyp0 is None else check_hyp(hyp0, D, E, "hyp0")
    gen = np.random.default_rng(rng)
    lsx = log_std(X)
    # every restart's perturbation drawn up front, output by output: the draws do not depend
    # on the order the outputs finish in
    kicks = [[gen.standard_normal(D + 2) for _ in range(s.restarts)] for _ in range(E)]

    def one_output(a: int) -> tuple[np.ndarray, int]:
        y = Y[:, a]
        bounds = hyp_bounds(lsx, y, s)
        x0 = clip_to(start[:, a], bounds)

        def f(h):
            v, g = _nlml_full_core(h, X, y)
            pv, pg = penalty(h, lsx, s)
            return v + pv, g + pg

        tracker = BestTracker(f, failures=(CholeskyError,))
        try:
            v0, _ = f(x0)
        except CholeskyError as exc:
            raise ValueError(f"output {a}: K_y not positive definite at the start "
                             f"hyp[:, {a}]={x0.tolist()} ({exc})") from None
        if not math.isfinite(v0):
            raise ValueError(f"output {a}: non-finite objective {v0} at the start "
                             f"hyp[:, {a}]={x0.tolist()}")
        tracker(x0)
        run_lbfgsb(tracker, x0, bounds, s.max_iter, s.progress())
        for kick in kicks[a]:
            xr = clip_to(x0 + s.restart_scale * kick, bounds)
            run_lbfgsb(tracker, xr, bounds, s.max_iter, s.progress())
        return tracker.best_x, len(tracker.history)

    with OutputThreads(E) as threads:
        fits = threads.map(one_output)  # the outputs are independent GPs
    if stats is not None:
        stats["evals"] = stats.get("evals", 0) + sum(n for _, n in fits)
    return np.column_stack([h for h, _ in fits])


def precompute_full(X, Y, hyp):
    """beta (N, E) = K_y,a^-1 y_a and iK (E, N, N) = K_y,a^-1 (Cholesky, symmetrised)."""
    X, Y = check_xy(X, Y)
    N, D = X.shape
    E = Y.shape[1]
    hyp = check_hyp(hyp, D, E)
    beta = np.empty((N, E))
    iK = np.empty((E, N, N))
    for a in range(E):
        ell = np.exp(hyp[:D, a])
        Ky = se_kernel(X, X, ell, math.exp(2 * hyp[D, a]))
        Ky[np.diag_indices(N)] += math.exp(2 * hyp[D + 1, a])
        try:
            L = chol(Ky)
        except CholeskyError as exc:
            raise ValueError(f"output {a}: K_y not positive definite at "
                             f"hyp[:, {a}]={hyp[:, a].tolist()} ({exc})") from None
        beta[:, a] = cho_solve((L, True), Y[:, a])
        Ki, _ = dpotri(L, lower=1)
        iK[a] = np.tril(Ki) + np.tril(Ki, -1).T
    return beta, iK
