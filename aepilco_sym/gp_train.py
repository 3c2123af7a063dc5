"""GP hyperparameter training (full GP and FITC sparse GP) in numpy/scipy.

Conventions (see NOTATION.md):

- training inputs ``X`` (N, D), targets ``Y`` (N, E); one independent GP per output column a;
- ``hyp`` (D+2, E): column a = [log ell_1..ell_D, log sf, log sn];
- kernel k(x, x') = sf^2 exp(-sum_d (x_d - x'_d)^2 / (2 ell_d^2)), K_y = K + sn^2 I, zero mean.

Objectives are negative log marginal likelihoods with analytic gradients (Cholesky based, the
log-determinant is 2 sum log diag L), plus two soft "curb" penalties (high even power):

- length-scale curb: sum_d ((log ell_d - log std_d(X)) / log(ls_ratio))^p, which is ~0 while
  ell_d is within a factor ``ls_ratio`` of the std of input dimension d and blows up beyond;
- signal-to-noise curb: ((log sf - log sn) / log(snr_max))^p, ~0 while sf/sn < snr_max (being an
  even power it equally curbs sn/sf > snr_max, which is harmless).

Noise floor: enforced as a hard lower bound log sn >= log(noise_floor) inside the L-BFGS-B box
(no penalty). The box also has wide "safety" limits on the other hyperparameters (see
:func:`_hyp_bounds`), far outside the region allowed by the curbs, that only stop line searches
from wandering into overflow.

No thread pools are created here; numpy/BLAS is used as configured by the caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_solve, solve_triangular
from scipy.linalg.lapack import dpotrf, dpotri
from scipy.optimize import minimize

from .optimize import failed_probe

__all__ = [
    "GPTrainSettings",
    "neg_log_marglik",
    "fitc_neg_log_marglik",
    "train_full",
    "precompute_full",
    "train_fitc",
    "precompute_fitc",
    "predict",
]

_LOG2PI = math.log(2.0 * math.pi)
# Safety box half-width (in log space) for hyperparameters other than the noise lower bound.
_SAFETY_LOG = math.log(1e4)


@dataclass(frozen=True)
class GPTrainSettings:
    """Settings of GP hyperparameter training."""

    noise_floor: float = 1e-3
    """Minimum noise standard deviation sn. Enforced as the hard lower bound
    log sn >= log(noise_floor) of the L-BFGS-B box (so sn^2 >= noise_floor^2 also acts as the
    jitter of the full-GP Cholesky). A warm start below the floor is clipped onto it."""

    ls_ratio: float = 100.0
    """Length-scale curb: log ell_d is kept within about +-log(ls_ratio) of log std_d(X) by the
    penalty ((log ell_d - log std_d) / log(ls_ratio))^penalty_power. Must be > 1."""

    snr_max: float = 500.0
    """Signal-to-noise curb: sf / sn is kept below about snr_max by the penalty
    ((log sf - log sn) / log(snr_max))^penalty_power. Must be > 1."""

    penalty_power: int = 30
    """Even exponent p >= 2 of both curb penalties (high: flat inside, steep wall outside)."""

    max_iter: int = 300
    """Maximum number of L-BFGS-B iterations per optimisation run (per output for the full GP,
    for the joint problem for FITC)."""

    restarts: int = 0
    """Number of extra full-GP optimisation runs per output from random perturbations of the
    start (N(0, restart_scale^2) added to every log-hyperparameter); the best run wins. Not used
    by FITC training."""

    restart_scale: float = 0.5
    """Standard deviation of the log-space perturbation used for restarts."""

    fitc_jitter: float = 1e-6
    """FITC: jitter added to Kuu, relative to the signal variance: Kuu + fitc_jitter * sf^2 I.
    The same Kuu is used in training, in :func:`precompute_fitc` and hence in prediction."""

    fitc_init_subset: int = 256
    """FITC without a warm start hyp0: hyperparameters are first fitted by :func:`train_full`
    on a random subset of at most this many training points, then optimised jointly with the
    inducing inputs on the FITC objective."""

    def __post_init__(self) -> None:
        def _bad(name: str, why: str) -> None:
            raise ValueError(f"GPTrainSettings.{name}={getattr(self, name)!r}: {why}")

        for name in ("noise_floor", "ls_ratio", "snr_max", "restart_scale", "fitc_jitter"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                _bad(name, "must be a finite real number")
        if not self.noise_floor > 0:
            _bad("noise_floor", "must be > 0")
        if not self.ls_ratio > 1:
            _bad("ls_ratio", "must be > 1")
        if not self.snr_max > 1:
            _bad("snr_max", "must be > 1")
        if not self.restart_scale > 0:
            _bad("restart_scale", "must be > 0")
        if not self.fitc_jitter >= 0:
            _bad("fitc_jitter", "must be >= 0")
        for name, lo in (("penalty_power", 2), ("max_iter", 1), ("restarts", 0),
                         ("fitc_init_subset", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                _bad(name, "must be an integer")
            if v < lo:
                _bad(name, f"must be >= {lo}")
        if self.penalty_power % 2 != 0:
            _bad("penalty_power", "must be even")


# --------------------------------------------------------------------------------------------
# validation helpers


def _as_matrix(A, name: str, ncols: int | None = None, min_rows: int = 1) -> np.ndarray:
    A = np.asarray(A, dtype=float)
    if A.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array, got shape {A.shape}")
    if A.shape[0] < min_rows:
        raise ValueError(f"{name} must have at least {min_rows} row(s), got shape {A.shape}")
    if A.shape[1] < 1:
        raise ValueError(f"{name} must have at least one column, got shape {A.shape}")
    if ncols is not None and A.shape[1] != ncols:
        raise ValueError(f"{name} must have {ncols} columns, got shape {A.shape}")
    _check_finite(A, name)
    return A


def _check_finite(A: np.ndarray, name: str) -> None:
    bad = ~np.isfinite(A)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{name} contains non-finite values (first at index {idx}: {A[idx]})")


def _check_xy(X, Y) -> tuple[np.ndarray, np.ndarray]:
    X = _as_matrix(X, "X")
    Y = _as_matrix(Y, "Y")
    if Y.shape[0] != X.shape[0]:
        raise ValueError(f"Y has {Y.shape[0]} rows but X has {X.shape[0]} (shapes {Y.shape}, "
                         f"{X.shape})")
    return X, Y


def _check_hyp(hyp, D: int, E: int, name: str = "hyp") -> np.ndarray:
    hyp = np.asarray(hyp, dtype=float)
    if hyp.shape != (D + 2, E):
        raise ValueError(f"{name} must have shape (D+2, E) = {(D + 2, E)}, got {hyp.shape}")
    _check_finite(hyp, name)
    return hyp


def _check_y_hyp_a(y, hyp_a, N: int, D: int) -> tuple[np.ndarray, np.ndarray]:
    """One output's targets y (N,) and hyperparameters hyp_a (D+2,), finite."""
    y = np.asarray(y, dtype=float)
    if y.shape != (N,):
        raise ValueError(f"y must have shape (N,) = {(N,)}, got {y.shape}")
    _check_finite(y, "y")
    hyp_a = np.asarray(hyp_a, dtype=float)
    if hyp_a.shape != (D + 2,):
        raise ValueError(f"hyp_a must have shape (D+2,) = {(D + 2,)}, got {hyp_a.shape}")
    _check_finite(hyp_a, "hyp_a")
    return y, hyp_a


def _check_settings(settings) -> GPTrainSettings:
    if settings is None:
        return GPTrainSettings()
    if not isinstance(settings, GPTrainSettings):
        raise ValueError(f"settings must be a GPTrainSettings, got {type(settings).__name__}")
    return settings


# --------------------------------------------------------------------------------------------
# kernels and penalties


def _sqdist(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances between rows (A, B already divided by the length-scales)."""
    d2 = (A * A).sum(1)[:, None] + (B * B).sum(1)[None, :] - 2.0 * (A @ B.T)
    return np.maximum(d2, 0.0)


def _kernel(A: np.ndarray, B: np.ndarray, ell: np.ndarray, sf2: float) -> np.ndarray:
    return sf2 * np.exp(-0.5 * _sqdist(A / ell, B / ell))


def _log_std(X: np.ndarray) -> np.ndarray:
    """Log of the per-dimension std of X (reference of the length-scale curb); a constant
    column (std 0, e.g. N = 1) uses std 1."""
    s = X.std(axis=0)
    s = np.where(s > 0, s, 1.0)
    return np.log(s)


def _y_scale(y: np.ndarray, noise_floor: float) -> float:
    s = float(np.std(y))
    return s if s > noise_floor else max(noise_floor, float(np.max(np.abs(y))), 1.0)


def _penalty(hyp_a: np.ndarray, log_std_x: np.ndarray, s: GPTrainSettings):
    """Curb penalties and their gradient wrt hyp_a."""
    D = log_std_x.size
    p = s.penalty_power
    g = np.zeros(D + 2)
    c_ell = math.log(s.ls_ratio)
    u = (hyp_a[:D] - log_std_x) / c_ell
    val = float(np.sum(u**p))
    g[:D] = p * u ** (p - 1) / c_ell
    c_snr = math.log(s.snr_max)
    r = (hyp_a[D] - hyp_a[D + 1]) / c_snr
    val += r**p
    g[D] = p * r ** (p - 1) / c_snr
    g[D + 1] = -g[D]
    return val, g


def _hyp_bounds(log_std_x: np.ndarray, y: np.ndarray, s: GPTrainSettings):
    """L-BFGS-B box for one output: log sn >= log(noise_floor) (the noise floor) and wide safety
    limits: log ell_d within log std_d +- 2 log(ls_ratio) (curb penalty there ~2^p), log sf and
    log sn within log(scale(y)) +- log(1e4) (with scale(y) >= noise_floor)."""
    ly = math.log(_y_scale(y, s.noise_floor))
    lo_n = math.log(s.noise_floor)
    w = 2.0 * math.log(s.ls_ratio)
    b = [(float(m - w), float(m + w)) for m in log_std_x]
    b.append((ly - _SAFETY_LOG, ly + _SAFETY_LOG))
    b.append((lo_n, max(ly + _SAFETY_LOG, lo_n + 1.0)))
    return b


def _clip_to(x: np.ndarray, bounds) -> np.ndarray:
    lo = np.array([-np.inf if b[0] is None else b[0] for b in bounds], dtype=float)
    hi = np.array([np.inf if b[1] is None else b[1] for b in bounds], dtype=float)
    return np.clip(x, lo, hi)


class _CholeskyError(Exception):
    pass


def _chol(A: np.ndarray) -> np.ndarray:
    L, info = dpotrf(A, lower=1, clean=1)
    if info != 0:
        raise _CholeskyError(f"Cholesky failed (info={info})")
    return L


# --------------------------------------------------------------------------------------------
# full GP


def _nlml_full_core(hyp_a: np.ndarray, X: np.ndarray, y: np.ndarray):
    """Full-GP NLML and gradient (no penalties). Raises _CholeskyError."""
    N, D = X.shape
    ell = np.exp(hyp_a[:D])
    sf2 = math.exp(2.0 * hyp_a[D])
    sn2 = math.exp(2.0 * hyp_a[D + 1])
    K = _kernel(X, X, ell, sf2)
    Ky = K.copy()
    Ky[np.diag_indices(N)] += sn2
    L = _chol(Ky)
    alpha = cho_solve((L, True), y)
    Ki, info = dpotri(L, lower=1)
    if info != 0:
        raise _CholeskyError(f"dpotri failed (info={info})")
    Ki = np.tril(Ki) + np.tril(Ki, -1).T
    val = 0.5 * float(y @ alpha) + float(np.sum(np.log(np.diag(L)))) + 0.5 * N * _LOG2PI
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
    s = _check_settings(settings)
    X = _as_matrix(X, "X")
    N, D = X.shape
    y, hyp_a = _check_y_hyp_a(y, hyp_a, N, D)
    try:
        val, g = _nlml_full_core(hyp_a, X, y)
    except _CholeskyError as exc:
        raise ValueError(f"K_y not positive definite at hyp_a={hyp_a.tolist()}: {exc}") from None
    pv, pg = _penalty(hyp_a, _log_std(X), s)
    return val + pv, g + pg


def _default_hyp(X: np.ndarray, Y: np.ndarray, s: GPTrainSettings) -> np.ndarray:
    """Length-scales = std of X per dimension, sf = std of y, sn = sf / 10."""
    D, E = X.shape[1], Y.shape[1]
    hyp = np.empty((D + 2, E))
    lsx = _log_std(X)
    for a in range(E):
        lsf = math.log(_y_scale(Y[:, a], s.noise_floor))
        hyp[:D, a] = lsx
        hyp[D, a] = lsf
        hyp[D + 1, a] = max(lsf - math.log(10.0), math.log(s.noise_floor))
    return hyp


class _BestTracker:
    """Wraps an objective; remembers the best finite point evaluated. A trial point where the
    Cholesky fails or the objective is not finite is reported to the optimiser as a large
    finite value with zero gradient, so that the L-BFGS-B line search backtracks (with +inf it
    stops at once); such points are never returned."""

    def __init__(self, f):
        self.f = f
        self.best_val = math.inf
        self.best_x = None

    def _fail(self, x):
        return failed_probe(self.best_val, x)

    def __call__(self, x):
        try:
            val, g = self.f(x)
        except _CholeskyError:
            return self._fail(x)
        if not (math.isfinite(val) and np.all(np.isfinite(g))):
            return self._fail(x)
        if val < self.best_val:
            self.best_val = float(val)
            self.best_x = np.array(x, dtype=float, copy=True)
        return val, g


def _run_lbfgsb(tracker: _BestTracker, x0: np.ndarray, bounds, max_iter: int) -> None:
    res = minimize(tracker, x0, jac=True, method="L-BFGS-B", bounds=bounds,
                   options={"maxiter": int(max_iter)})
    # the optimiser's final point is normally among the tracked ones; evaluate it to be sure
    x = np.asarray(res.x, dtype=float)
    if x.shape == x0.shape and np.all(np.isfinite(x)):
        tracker(_clip_to(x, bounds))


def train_full(X, Y, hyp0=None, settings: GPTrainSettings | None = None, rng=None) -> np.ndarray:
    """Train the hyperparameters of E independent full GPs by L-BFGS-B (analytic gradients).

    X (N, D), Y (N, E); hyp0 (D+2, E) warm start (e.g. the previous trial's fit; clipped into
    the box, in particular onto the noise floor) or None for the default init (length-scales =
    std of X, sf = std of y, sn = sf/10). rng: numpy Generator / seed / None, used only for
    restarts. Returns hyp (D+2, E): per output the best point evaluated, so never worse than
    the start. Raises ValueError if K_y is not positive definite at the start.
    """
    s = _check_settings(settings)
    X, Y = _check_xy(X, Y)
    N, D = X.shape
    E = Y.shape[1]
    start = _default_hyp(X, Y, s) if hyp0 is None else _check_hyp(hyp0, D, E, "hyp0")
    gen = np.random.default_rng(rng)
    lsx = _log_std(X)
    out = np.empty((D + 2, E))
    for a in range(E):
        y = Y[:, a]
        bounds = _hyp_bounds(lsx, y, s)
        x0 = _clip_to(start[:, a], bounds)

        def f(h, y=y):
            v, g = _nlml_full_core(h, X, y)
            pv, pg = _penalty(h, lsx, s)
            return v + pv, g + pg

        tracker = _BestTracker(f)
        try:
            v0, _ = f(x0)
        except _CholeskyError as exc:
            raise ValueError(f"output {a}: K_y not positive definite at the start "
                             f"hyp[:, {a}]={x0.tolist()} ({exc})") from None
        if not math.isfinite(v0):
            raise ValueError(f"output {a}: non-finite objective {v0} at the start "
                             f"hyp[:, {a}]={x0.tolist()}")
        tracker(x0)
        _run_lbfgsb(tracker, x0, bounds, s.max_iter)
        for _ in range(s.restarts):
            xr = _clip_to(x0 + s.restart_scale * gen.standard_normal(D + 2), bounds)
            _run_lbfgsb(tracker, xr, bounds, s.max_iter)
        out[:, a] = tracker.best_x
    return out


def precompute_full(X, Y, hyp):
    """beta (N, E) = K_y,a^-1 y_a and iK (E, N, N) = K_y,a^-1 (Cholesky, symmetrised)."""
    X, Y = _check_xy(X, Y)
    N, D = X.shape
    E = Y.shape[1]
    hyp = _check_hyp(hyp, D, E)
    beta = np.empty((N, E))
    iK = np.empty((E, N, N))
    for a in range(E):
        ell = np.exp(hyp[:D, a])
        Ky = _kernel(X, X, ell, math.exp(2 * hyp[D, a]))
        Ky[np.diag_indices(N)] += math.exp(2 * hyp[D + 1, a])
        try:
            L = _chol(Ky)
        except _CholeskyError as exc:
            raise ValueError(f"output {a}: K_y not positive definite at "
                             f"hyp[:, {a}]={hyp[:, a].tolist()} ({exc})") from None
        beta[:, a] = cho_solve((L, True), Y[:, a])
        Ki, _ = dpotri(L, lower=1)
        iK[a] = np.tril(Ki) + np.tril(Ki, -1).T
    return beta, iK


# --------------------------------------------------------------------------------------------
# FITC


def _fitc_core(hyp_a: np.ndarray, Xu: np.ndarray, X: np.ndarray, y: np.ndarray, jitter: float):
    """FITC NLML of one output and its gradients wrt hyp_a and Xu (no penalties).

    C = Q + Lambda, Q = Kfu Kuu^-1 Kuf, Lambda = diag(Kff - Q) + sn^2 I. With Luu = chol(Kuu),
    V = Luu^-1 Kuf, Sigma' = I + V Lambda^-1 V^T = Lb Lb^T (so Sigma = Luu Sigma' Luu^T),
    log|C| = sum log Lambda + 2 sum log diag Lb and C^-1 = Lambda^-1 - B^T B, B = Lb^-1 V
    Lambda^-1. Cost O(N M^2). Raises _CholeskyError.
    """
    N, D = X.shape
    M = Xu.shape[0]
    ell = np.exp(hyp_a[:D])
    ell2 = ell**2
    sf2 = math.exp(2.0 * hyp_a[D])
    sn2 = math.exp(2.0 * hyp_a[D + 1])
    Kuu_k = _kernel(Xu, Xu, ell, sf2)
    Kuu_k[np.diag_indices(M)] = sf2
    Kuu = Kuu_k.copy()
    Kuu[np.diag_indices(M)] += jitter * sf2
    Kuf = _kernel(Xu, X, ell, sf2)
    Luu = _chol(Kuu)
    V = solve_triangular(Luu, Kuf, lower=True, check_finite=False)
    # diag(Kff - Q) >= 0 in exact arithmetic (jittered Kuu); clip round-off
    lam = np.maximum(sf2 - (V * V).sum(0), 0.0) + sn2
    ilam = 1.0 / lam
    Sp = (V * ilam) @ V.T
    Sp[np.diag_indices(M)] += 1.0
    Lb = _chol(Sp)
    B = solve_triangular(Lb, V * ilam, lower=True, check_finite=False)
    By = B @ y
    alpha = y * ilam - B.T @ By
    val = 0.5 * (float(np.sum(np.log(lam))) + 2.0 * float(np.sum(np.log(np.diag(Lb))))
                 + float(y @ alpha) + N * _LOG2PI)
    # W = C^-1 - alpha alpha^T; w = diag(W)
    w = ilam - (B * B).sum(0) - alpha**2
    # d nlml = 0.5 tr(Wt dQ) + 0.5 w.dKff_diag + 0.5 sum(w) dsn2 with Wt = W - diag(w), so
    # d nlml / d Kuf = R Wt and d nlml / d Kuu = -0.5 R Wt R^T, R = Kuu^-1 Kuf = Luu^-T V.
    # R Wt = Luu^-T H with H = V C^-1 - (V alpha) alpha^T - V diag(w), and
    # V C^-1 = V Lambda^-1 - V B^T B = Sigma'^-1 V Lambda^-1 = Lb^-T B.
    H = (solve_triangular(Lb, B, lower=True, trans="T", check_finite=False)
         - np.outer(V @ alpha, alpha) - V * w)
    G_uf = solve_triangular(Luu, H, lower=True, trans="T", check_finite=False)
    T = solve_triangular(Luu, H @ V.T, lower=True, trans="T", check_finite=False)
    G_uu = -0.5 * solve_triangular(Luu, T.T, lower=True, trans="T", check_finite=False)
    G_uu = 0.5 * (G_uu + G_uu.T)
    A_uf = G_uf * Kuf
    A_uu = G_uu * Kuu_k
    r_uf = A_uf.sum(1)
    c_uf = A_uf.sum(0)
    r_uu = A_uu.sum(1)
    AufX = A_uf @ X
    AuuU = A_uu @ Xu
    g = np.empty(D + 2)
    g[:D] = ((Xu * Xu * r_uf[:, None]).sum(0) + (X * X * c_uf[:, None]).sum(0)
             - 2.0 * (Xu * AufX).sum(0)
             + 2.0 * (Xu * Xu * r_uu[:, None]).sum(0) - 2.0 * (Xu * AuuU).sum(0)) / ell2
    g[D] = 2.0 * float(A_uf.sum()) + 2.0 * float(np.sum(G_uu * Kuu)) + sf2 * float(w.sum())
    g[D + 1] = sn2 * float(w.sum())
    gXu = -((Xu * r_uf[:, None] - AufX) + 2.0 * (Xu * r_uu[:, None] - AuuU)) / ell2
    return val, g, gXu


def fitc_neg_log_marglik(hyp_a, Xu, X, y, settings: GPTrainSettings | None = None):
    """FITC negative log marginal likelihood of ONE output, including the curb penalties.

    hyp_a (D+2,), Xu (M, D) inducing inputs, X (N, D), y (N,). Kuu carries the jitter
    settings.fitc_jitter * sf^2. Returns (value, grad wrt hyp_a (D+2,), grad wrt Xu (M, D)).
    """
    s = _check_settings(settings)
    X = _as_matrix(X, "X")
    N, D = X.shape
    Xu = _as_matrix(Xu, "Xu", ncols=D)
    y, hyp_a = _check_y_hyp_a(y, hyp_a, N, D)
    try:
        val, g, gXu = _fitc_core(hyp_a, Xu, X, y, s.fitc_jitter)
    except _CholeskyError as exc:
        raise ValueError(f"FITC Cholesky failed at hyp_a={hyp_a.tolist()}: {exc}") from None
    pv, pg = _penalty(hyp_a, _log_std(X), s)
    return val + pv, g + pg, gXu


def train_fitc(X, Y, n_inducing: int, hyp0=None, Xu0=None,
               settings: GPTrainSettings | None = None, rng=None):
    """Train FITC sparse GPs: E outputs sharing M inducing inputs Xu.

    Init: Xu from Xu0 (warm start) or a random subset of the rows of X (rng); hyp from hyp0 or
    a :func:`train_full` fit on a random subset of at most settings.fitc_init_subset points.
    Then the hyperparameters of all outputs and Xu are optimised jointly by L-BFGS-B on
    sum_a FITC-NLML_a + curb penalties (noise floor as a bound, Xu unbounded). Returns
    (hyp (D+2, E), Xu (M, D)), the best point evaluated (never worse than the start).
    """
    s = _check_settings(settings)
    X, Y = _check_xy(X, Y)
    N, D = X.shape
    E = Y.shape[1]
    if isinstance(n_inducing, bool) or not isinstance(n_inducing, (int, np.integer)):
        raise ValueError(f"n_inducing must be an integer, got {n_inducing!r}")
    M = int(n_inducing)
    if M < 1:
        raise ValueError(f"n_inducing must be >= 1, got {M}")
    gen = np.random.default_rng(rng)
    if Xu0 is not None:
        Xu = _as_matrix(Xu0, "Xu0", ncols=D)
        if Xu.shape[0] != M:
            raise ValueError(f"Xu0 has {Xu.shape[0]} rows but n_inducing={M}")
    else:
        if M > N:
            raise ValueError(f"n_inducing={M} > N={N} training points; pass Xu0")
        Xu = X[np.sort(gen.choice(N, size=M, replace=False))].copy()
    if hyp0 is not None:
        hyp = _check_hyp(hyp0, D, E, "hyp0")
    else:
        n_sub = min(N, s.fitc_init_subset)
        idx = np.sort(gen.choice(N, size=n_sub, replace=False))
        hyp = train_full(X[idx], Y[idx], settings=s, rng=gen)
    lsx = _log_std(X)
    bounds = []
    for a in range(E):
        bounds += _hyp_bounds(lsx, Y[:, a], s)
    nh = (D + 2) * E
    bounds += [(None, None)] * (M * D)
    hyp = np.column_stack([_clip_to(hyp[:, a], bounds[a * (D + 2):(a + 1) * (D + 2)])
                           for a in range(E)])

    def pack(h, U):
        return np.concatenate([h.T.ravel(), U.ravel()])

    def unpack(z):
        return z[:nh].reshape(E, D + 2).T, z[nh:].reshape(M, D)

    def f(z):
        h, U = unpack(z)
        val = 0.0
        gh = np.empty((E, D + 2))
        gU = np.zeros((M, D))
        for a in range(E):
            v, g, gu = _fitc_core(h[:, a], U, X, Y[:, a], s.fitc_jitter)
            pv, pg = _penalty(h[:, a], lsx, s)
            val += v + pv
            gh[a] = g + pg
            gU += gu
        return val, np.concatenate([gh.ravel(), gU.ravel()])

    z0 = pack(hyp, Xu)
    for a in range(E):
        try:
            _fitc_core(hyp[:, a], Xu, X, Y[:, a], s.fitc_jitter)
        except _CholeskyError as exc:
            raise ValueError(f"output {a}: FITC Cholesky failed at the start "
                             f"hyp[:, {a}]={hyp[:, a].tolist()} ({exc})") from None
    tracker = _BestTracker(f)
    tracker(z0)
    if tracker.best_x is None:
        raise ValueError(f"non-finite FITC objective at the start hyp={hyp.tolist()}")
    _run_lbfgsb(tracker, z0, bounds, s.max_iter)
    h, U = unpack(tracker.best_x)
    return h.copy(), U.copy()


def precompute_fitc(X, Y, Xu, hyp, settings: GPTrainSettings | None = None):
    """FITC prediction weights: beta (M, E) = Sigma_a^-1 Kuf Lambda_a^-1 y_a and
    iK (E, M, M) = Kuu^-1 - Sigma_a^-1, Sigma_a = Kuu + Kuf Lambda_a^-1 Kfu,
    Lambda_a = diag(Kff - Qff) + sn_a^2 I; Kuu includes the jitter settings.fitc_jitter * sf^2.

    Then mu_a(x) = k_a(x, Xu) beta_a and var_a(x) = sf_a^2 - k_a(x, Xu) iK_a k_a(Xu, x)
    (see :func:`predict` with X = Xu).
    """
    s = _check_settings(settings)
    X, Y = _check_xy(X, Y)
    N, D = X.shape
    E = Y.shape[1]
    Xu = _as_matrix(Xu, "Xu", ncols=D)
    M = Xu.shape[0]
    hyp = _check_hyp(hyp, D, E)
    beta = np.empty((M, E))
    iK = np.empty((E, M, M))
    I = np.eye(M)
    for a in range(E):
        ell = np.exp(hyp[:D, a])
        sf2 = math.exp(2 * hyp[D, a])
        sn2 = math.exp(2 * hyp[D + 1, a])
        Kuu = _kernel(Xu, Xu, ell, sf2)
        Kuu[np.diag_indices(M)] = sf2 * (1.0 + s.fitc_jitter)
        Kuf = _kernel(Xu, X, ell, sf2)
        try:
            Luu = _chol(Kuu)
            V = solve_triangular(Luu, Kuf, lower=True, check_finite=False)
            lam = np.maximum(sf2 - (V * V).sum(0), 0.0) + sn2
            Vs = V / np.sqrt(lam)
            Sp = Vs @ Vs.T + I
            Lb = _chol(Sp)
        except _CholeskyError as exc:
            raise ValueError(f"output {a}: FITC Cholesky failed at "
                             f"hyp[:, {a}]={hyp[:, a].tolist()} ({exc})") from None
        By = solve_triangular(Lb, V @ (Y[:, a] / lam), lower=True, check_finite=False)
        # beta = Luu^-T Lb^-T B y
        t = solve_triangular(Lb, By, lower=True, trans="T", check_finite=False)
        beta[:, a] = solve_triangular(Luu, t, lower=True, trans="T", check_finite=False)
        # iK = Luu^-T (I - Sigma'^-1) Luu^-1, Sigma'^-1 = Lb^-T Lb^-1
        Lbi = solve_triangular(Lb, I, lower=True, check_finite=False)
        P = I - Lbi.T @ Lbi
        Luui = solve_triangular(Luu, I, lower=True, check_finite=False)
        iKa = Luui.T @ P @ Luui
        iK[a] = 0.5 * (iKa + iKa.T)
    return beta, iK


# --------------------------------------------------------------------------------------------
# prediction


def predict(X, beta, iK, hyp, Xstar):
    """Latent GP posterior at deterministic inputs Xstar (k, D).

    X (n, D): training inputs (full GP) or inducing inputs Xu (FITC); beta (n, E); iK
    (E, n, n). Returns mean (k, E) = k_a(x, X) beta_a and var (k, E) = sf_a^2 -
    k_a(x, X) iK_a k_a(X, x), clipped at 0 against round-off.
    """
    X = _as_matrix(X, "X")
    n, D = X.shape
    beta = _as_matrix(beta, "beta")
    if beta.shape[0] != n:
        raise ValueError(f"beta must have shape (n, E) with n={n}, got {beta.shape}")
    E = beta.shape[1]
    iK = np.asarray(iK, dtype=float)
    if iK.shape != (E, n, n):
        raise ValueError(f"iK must have shape (E, n, n) = {(E, n, n)}, got {iK.shape}")
    _check_finite(iK, "iK")
    hyp = _check_hyp(hyp, D, E)
    Xstar = np.asarray(Xstar, dtype=float)
    if Xstar.ndim == 2 and Xstar.shape[0] == 0 and Xstar.shape[1] == D:
        return np.zeros((0, E)), np.zeros((0, E))
    Xstar = _as_matrix(Xstar, "Xstar", ncols=D)
    k = Xstar.shape[0]
    mean = np.empty((k, E))
    var = np.empty((k, E))
    for a in range(E):
        ell = np.exp(hyp[:D, a])
        sf2 = math.exp(2 * hyp[D, a])
        Ks = _kernel(Xstar, X, ell, sf2)
        mean[:, a] = Ks @ beta[:, a]
        var[:, a] = sf2 - np.einsum("ij,ij->i", Ks @ iK[a], Ks)
    return mean, np.maximum(var, 0.0)
