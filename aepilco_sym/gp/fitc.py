"""FITC sparse GPs: E outputs sharing Mu inducing inputs Xu (Mu = ``n_inducing``).

Negative log marginal likelihood with exact gradients in the hyperparameters and in Xu, joint
training of both by L-BFGS-B, and the prediction weights. Cost O(N Mu^2) per evaluation; the
E outputs' terms of each evaluation run side by side on $AEPILCO_THREADS threads (outputs.py),
with the same numbers on any thread count.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_triangular

from ..util.tracker import BestTracker
from ..util.validate import as_array, integer
from .curbs import clip_to, hyp_bounds, penalty, run_lbfgsb
from .full import train_full
from .outputs import OutputThreads
from .se import LOG_2PI, CholeskyError, check_hyp, check_xy, chol, log_std, se_kernel, tri_inv
from .settings import GPTrainSettings, check_settings


def _fitc_core(hyp_a: np.ndarray, Xu: np.ndarray, X: np.ndarray, y: np.ndarray, jitter: float):
    """FITC NLML of one output and its gradients wrt hyp_a and Xu (no penalties).

    C = Q + Lambda, Q = Kfu Kuu^-1 Kuf, Lambda = diag(Kff - Q) + sn^2 I. With Luu = chol(Kuu),
    V = Luu^-1 Kuf, Sigma' = I + V Lambda^-1 V^T = Lb Lb^T (so Sigma = Luu Sigma' Luu^T),
    log|C| = sum log Lambda + 2 sum log diag Lb and C^-1 = Lambda^-1 - Vl^T Sigma'^-1 Vl,
    Vl = V Lambda^-1. Cost O(N Mu^2): four N x Mu x Mu products and one symmetric rank-N
    update. The elementwise passes over Mu x N arrays reuse two buffers (``buf``, then Vl once
    it is spent) instead of a fresh array each: a fresh one is a fresh mmap at these sizes,
    whose page faults cost as much as the pass. Raises CholeskyError.
    """
    N, D = X.shape
    Mu = Xu.shape[0]
    ell = np.exp(hyp_a[:D])
    ell2 = ell**2
    sf2 = math.exp(2.0 * hyp_a[D])
    sn2 = math.exp(2.0 * hyp_a[D + 1])
    Kuu_k = se_kernel(Xu, Xu, ell, sf2)
    Kuu_k[np.diag_indices(Mu)] = sf2
    Kuu = Kuu_k.copy()
    Kuu[np.diag_indices(Mu)] += jitter * sf2
    Kuf = se_kernel(Xu, X, ell, sf2)
    # triangular inverses once, then every O(N Mu^2) step is a matrix product: numpy's
    # products release the GIL (so the outputs' threads run in parallel) and run several times
    # faster per flop than scipy's triangular solves, which hold it
    Luu = chol(Kuu)
    Li = tri_inv(Luu)
    V = Li @ Kuf
    buf = np.multiply(V, V)
    # diag(Kff - Q) >= 0 in exact arithmetic (jittered Kuu); clip round-off
    lam = np.maximum(sf2 - buf.sum(0), 0.0) + sn2
    ilam = 1.0 / lam
    S = np.multiply(V, np.sqrt(ilam), out=buf)
    Sp = S @ S.T  # numpy computes a product with its own transpose as a symmetric rank-k update
    Sp[np.diag_indices(Mu)] += 1.0
    Lb = chol(Sp)
    Lbi = tri_inv(Lb)
    Spi = Lbi.T @ Lbi  # Sigma'^-1, O(Mu^3): one O(N Mu^2) product with it replaces two with Lbi
    Vl = V * ilam
    PVl = Spi @ Vl  # Sigma'^-1 V Lambda^-1
    alpha = y * ilam - Vl.T @ (Spi @ (Vl @ y))
    val = 0.5 * (float(np.sum(np.log(lam))) + 2.0 * float(np.sum(np.log(np.diag(Lb))))
                 + float(y @ alpha) + N * LOG_2PI)
    # W = C^-1 - alpha alpha^T; w = diag(W), with diag(C^-1) = 1/lam - diag(Vl^T Sigma'^-1 Vl)
    w = ilam - np.multiply(Vl, PVl, out=buf).sum(0) - alpha**2
    # d nlml = 0.5 tr(Wt dQ) + 0.5 w.dKff_diag + 0.5 sum(w) dsn2 with Wt = W - diag(w), so
    # d nlml / d Kuf = R Wt and d nlml / d Kuu = -0.5 R Wt R^T, R = Kuu^-1 Kuf = Luu^-T V.
    # R Wt = Luu^-T H with H = V C^-1 - (V alpha) alpha^T - V diag(w), and
    # V C^-1 = V Lambda^-1 - V Vl^T Sigma'^-1 Vl = Sigma'^-1 V Lambda^-1.
    H = np.subtract(PVl, np.outer(V @ alpha, alpha, out=Vl), out=PVl)  # Vl is spent
    H -= np.multiply(V, w, out=buf)
    G_uf = np.matmul(Li.T, H, out=buf)
    T = Li.T @ (H @ V.T)
    G_uu = -0.5 * (Li.T @ T.T)
    G_uu = 0.5 * (G_uu + G_uu.T)
    A_uf = np.multiply(G_uf, Kuf, out=buf)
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

    hyp_a (D+2,), Xu (Mu, D) inducing inputs, X (N, D), y (N,). Kuu carries the jitter
    settings.fitc_jitter * sf^2. Returns (value, grad wrt hyp_a (D+2,), grad wrt Xu (Mu, D)).
    """
    s = check_settings(settings)
    X = as_array(X, "X", ("N", "D"))
    N, D = X.shape
    Xu = as_array(Xu, "Xu", ("Mu", D))
    y, hyp_a = as_array(y, "y", (N,)), as_array(hyp_a, "hyp_a", (D + 2,))
    try:
        val, g, gXu = _fitc_core(hyp_a, Xu, X, y, s.fitc_jitter)
    except CholeskyError as exc:
        raise ValueError(f"FITC Cholesky failed at hyp_a={hyp_a.tolist()}: {exc}") from None
    pv, pg = penalty(hyp_a, log_std(X), s)
    return val + pv, g + pg, gXu


def train_fitc(X, Y, n_inducing: int, hyp0=None, Xu0=None,
               settings: GPTrainSettings | None = None, rng=None, stats: dict | None = None):
    """Train FITC sparse GPs: E outputs sharing Mu inducing inputs Xu.

    Init: Xu from Xu0 (warm start) or a random subset of the rows of X (rng); hyp from hyp0 or
    a ``train_full`` fit on a random subset of at most settings.fitc_init_subset points.
    Then the hyperparameters of all outputs and Xu are optimised jointly by L-BFGS-B on
    sum_a FITC-NLML_a + curb penalties (noise floor as a bound, Xu unbounded). Returns
    (hyp (D+2, E), Xu (Mu, D)), the best point evaluated (never worse than the start).
    ``stats`` (a dict) gets ``evals`` increased by the objective evaluations made (those of
    the initial subset fit included).
    """
    s = check_settings(settings)
    X, Y = check_xy(X, Y)
    N, D = X.shape
    E = Y.shape[1]
    Mu = integer(n_inducing, "n_inducing")
    gen = np.random.default_rng(rng)
    if Xu0 is not None:
        Xu = as_array(Xu0, "Xu0", ("Mu", D))
        if Xu.shape[0] != Mu:
            raise ValueError(f"Xu0 has {Xu.shape[0]} rows but n_inducing={Mu}")
    else:
        if Mu > N:
            raise ValueError(f"n_inducing={Mu} > N={N} training points; pass Xu0")
        Xu = X[np.sort(gen.choice(N, size=Mu, replace=False))].copy()
    if hyp0 is not None:
        hyp = check_hyp(hyp0, D, E, "hyp0")
    else:
        n_sub = min(N, s.fitc_init_subset)
        idx = np.sort(gen.choice(N, size=n_sub, replace=False))
        hyp = train_full(X[idx], Y[idx], settings=s, rng=gen, stats=stats)
    lsx = log_std(X)
    bounds = []
    for a in range(E):
        bounds += hyp_bounds(lsx, Y[:, a], s)
    nh = (D + 2) * E
    bounds += [(None, None)] * (Mu * D)
    hyp = np.column_stack([clip_to(hyp[:, a], bounds[a * (D + 2):(a + 1) * (D + 2)])
                           for a in range(E)])

    def pack(h, U):
        return np.concatenate([h.T.ravel(), U.ravel()])

    def unpack(z):
        return z[:nh].reshape(E, D + 2).T, z[nh:].reshape(Mu, D)

    def f(z):
        h, U = unpack(z)
        val = 0.0
        gh = np.empty((E, D + 2))
        gU = np.zeros((Mu, D))
        terms = threads.map(lambda a: _fitc_core(h[:, a], U, X, Y[:, a], s.fitc_jitter))
        for a, (v, g, gu) in enumerate(terms):  # summed in output order: any thread count
            pv, pg = penalty(h[:, a], lsx, s)
            val += v + pv
            gh[a] = g + pg
            gU += gu
        return val, np.concatenate([gh.ravel(), gU.ravel()])

    z0 = pack(hyp, Xu)
    tracker = BestTracker(f, failures=(CholeskyError,))
    threads = OutputThreads(E)  # one pool for every evaluation of this training
    with threads:
        tracker(z0)
        if tracker.best_x is None:  # name the output that fails, if one does
            for a in range(E):
                try:
                    _fitc_core(hyp[:, a], Xu, X, Y[:, a], s.fitc_jitter)
                except CholeskyError as exc:
                    raise ValueError(f"output {a}: FITC Cholesky failed at the start "
                                     f"hyp[:, {a}]={hyp[:, a].tolist()} ({exc})") from None
            raise ValueError(f"non-finite FITC objective at the start hyp={hyp.tolist()}")
        run_lbfgsb(tracker, z0, bounds, s.max_iter, s.progress())
    if stats is not None:
        stats["evals"] = stats.get("evals", 0) + len(tracker.history)
    h, U = unpack(tracker.best_x)
    return h.copy(), U.copy()


def precompute_fitc(X, Y, Xu, hyp, settings: GPTrainSettings | None = None):
    """FITC prediction weights: beta (Mu, E) = Sigma_a^-1 Kuf Lambda_a^-1 y_a and
    iK (E, Mu, Mu) = Kuu^-1 - Sigma_a^-1, Sigma_a = Kuu + Kuf Lambda_a^-1 Kfu,
    Lambda_a = diag(Kff - Qff) + sn_a^2 I; Kuu includes the jitter settings.fitc_jitter * sf^2.

    Then mu_a(x) = k_a(x, Xu) beta_a and var_a(x) = sf_a^2 - k_a(x, Xu) iK_a k_a(Xu, x)
    (see ``predict`` with X = Xu).
    """
    s = check_settings(settings)
    X, Y = check_xy(X, Y)
    N, D = X.shape
    E = Y.shape[1]
    Xu = as_array(Xu, "Xu", ("Mu", D))
    Mu = Xu.shape[0]
    hyp = check_hyp(hyp, D, E)
    beta = np.empty((Mu, E))
    iK = np.empty((E, Mu, Mu))
    I = np.eye(Mu)
    for a in range(E):
        ell = np.exp(hyp[:D, a])
        sf2 = math.exp(2 * hyp[D, a])
        sn2 = math.exp(2 * hyp[D + 1, a])
        Kuu = se_kernel(Xu, Xu, ell, sf2)
        Kuu[np.diag_indices(Mu)] = sf2 * (1.0 + s.fitc_jitter)
        Kuf = se_kernel(Xu, X, ell, sf2)
        try:
            Luu = chol(Kuu)
            V = solve_triangular(Luu, Kuf, lower=True, check_finite=False)
            lam = np.maximum(sf2 - (V * V).sum(0), 0.0) + sn2
            Vs = V / np.sqrt(lam)
            Sp = Vs @ Vs.T + I
            Lb = chol(Sp)
        except CholeskyError as exc:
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
