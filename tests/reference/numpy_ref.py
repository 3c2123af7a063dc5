"""Plain-numpy reference implementation of PILCO's moment-matching prediction and cost.

Independent of the CasADi graphs: it is the speed baseline of the benchmarks and the
cross-check of the symbolic code. Names and shapes follow NOTATION.md.

Every block maps a Gaussian input x ~ N(m, S), m (D,), S (D, D), to the moments
(M, S_y, C) of its output y: M (E,) = E[y], S_y (E, E) = Cov[y] and C (D, E) =
S^-1 Cov[x, y] (PILCO's input-output factor). C is never formed by inverting S; for a
singular S (e.g. 0) it is the limit, the expected Jacobian E[dy/dx]^T (Stein's lemma:
Cov[x, g(x)] = S E[grad g] for Gaussian x, so C = E[grad g] whenever that exists).

Blocks: :func:`trig`, :func:`squash`, :func:`gp_moments`, :func:`rbf_policy`,
:func:`sat_cost`; composition: :func:`augment_moments`, :func:`propagate`,
:func:`rollout_cost`. Deterministic helpers for tests and Monte Carlo: :func:`se_kernel`,
:func:`gp_weights`, :func:`gp_mean_var`, :func:`rbf_policy_mean`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy.linalg import cho_solve, cholesky, solve_triangular

#: jitter the original package adds to the diagonal of the deterministic GP's variance (gp2)
GP2_JITTER = 1e-6
#: noise std of the RBF policy's pseudo-GP (signal std is 1)
POLICY_NOISE_STD = 0.01
#: floor added to Sigma_t before its Cholesky factor in ln|Sigma_t|
LOGDET_FLOOR = 1e-12


def _sym(A: np.ndarray) -> np.ndarray:
    A = np.asarray(A, float)
    return 0.5 * (A + A.T)


def _vec(m) -> np.ndarray:
    return np.asarray(m, float).reshape(-1)


# ---- 0. shared sin/cos moments ---------------------------------------------------------
def _sincos_moments(mu: np.ndarray, V: np.ndarray):
    """Moments of sin w and cos w for w ~ N(mu, V), mu (n,), V (n, n).

    Returns Es, Ec (n,) = E[sin w], E[cos w] and the (n, n) blocks
    SS = Cov[sin w, sin w], CC = Cov[cos w, cos w], SC[i, j] = Cov[sin w_i, cos w_j].

    With g_ij = exp(-(V_ii + V_jj)/2), product-to-sum formulas and
    E[cos(w_i -+ w_j)] = g_ij exp(+-V_ij) cos(mu_i -+ mu_j) (same for sin) give, after
    subtracting the product of the means (also written through g_ij),
        SS = g/2 [expm1(V) cos(mu_i - mu_j) - expm1(-V) cos(mu_i + mu_j)]
        CC = g/2 [expm1(V) cos(mu_i - mu_j) + expm1(-V) cos(mu_i + mu_j)]
        SC = g/2 [expm1(V) sin(mu_i - mu_j) + expm1(-V) sin(mu_i + mu_j)].
    The expm1 form is exact algebra (not an approximation) and is exactly 0 for V = 0.
    """
    v = np.diag(V)
    h = np.exp(-v / 2)
    Es, Ec = h * np.sin(mu), h * np.cos(mu)
    g = np.outer(h, h)
    ep, em = np.expm1(V), np.expm1(-V)
    dm = mu[:, None] - mu[None, :]
    sm = mu[:, None] + mu[None, :]
    SS = 0.5 * g * (ep * np.cos(dm) - em * np.cos(sm))
    CC = 0.5 * g * (ep * np.cos(dm) + em * np.cos(sm))
    SC = 0.5 * g * (ep * np.sin(dm) + em * np.sin(sm))
    return Es, Ec, SS, CC, SC


# ---- 1. trig augmentation --------------------------------------------------------------
def trig(m, S, idx: Sequence[int], e=None):
    """Moments of y = [e_1 sin x_i1, e_1 cos x_i1, e_2 sin x_i2, ...] (interleaved).

    m (D,), S (D, D); idx: 0-based angle indices (I of them); e (I,) optional amplitudes
    (default 1). Returns M (2I,), S_y (2I, 2I), C (D, 2I) with only rows idx non-zero:
    C[i_k, 2k] = e_k E[cos x_ik], C[i_k, 2k+1] = -e_k E[sin x_ik].
    """
    m, S = _vec(m), _sym(S)
    idx = list(idx)
    n = len(idx)
    e = np.ones(n) if e is None else _vec(e)
    Es, Ec, SS, CC, SC = _sincos_moments(m[idx], S[np.ix_(idx, idx)])
    M = np.empty(2 * n)
    M[0::2], M[1::2] = Es, Ec
    Sy = np.empty((2 * n, 2 * n))
    Sy[0::2, 0::2], Sy[1::2, 1::2] = SS, CC
    Sy[0::2, 1::2], Sy[1::2, 0::2] = SC, SC.T
    ee = np.repeat(e, 2)
    C = np.zeros((m.size, 2 * n))
    for k, i in enumerate(idx):
        C[i, 2 * k] = Ec[k]
        C[i, 2 * k + 1] = -Es[k]
    return ee * M, _sym(np.outer(ee, ee) * Sy), C * ee


# ---- 2. sine squashing -----------------------------------------------------------------
def squash(m, S, u_max):
    """Moments of u_k = u_max_k (9 sin v_k + sin 3 v_k) / 8 for v ~ N(m, S), all entries.

    m (U,), S (U, U), u_max (U,) -> M (U,), S_y (U, U), C (U, U) (diagonal).
    Exact: u = A sin(w) with w = [v; 3 v] ~ N([m; 3m], [[S, 3S], [3S, 9S]]) and
    A = [diag(9 u_max/8), diag(u_max/8)]; C = E[du/dv] = diag(u_max (9 E cos v + 3 E cos 3v)/8).
    """
    m, S = _vec(m), _sym(S)
    u_max = np.broadcast_to(_vec(u_max), m.shape)
    U = m.size
    mu = np.concatenate([m, 3 * m])
    V = np.block([[S, 3 * S], [3 * S, 9 * S]])
    Es, Ec, SS, _, _ = _sincos_moments(mu, V)
    A = np.hstack([np.diag(9 * u_max / 8), np.diag(u_max / 8)])
    M = A @ Es
    Sy = _sym(A @ SS @ A.T)
    C = np.diag(u_max * (9 * Ec[:U] + 3 * Ec[U:]) / 8)
    return M, Sy, C


# ---- 3. GP moment matching -------------------------------------------------------------
def se_kernel(A, B, ell, sf2) -> np.ndarray:
    """SE-ARD kernel matrix sf2 exp(-|(a - b)/ell|^2 / 2), A (n, D), B (k, D), ell (D,)."""
    A = np.asarray(A, float) / ell
    B = np.asarray(B, float) / ell
    d2 = np.sum(A * A, 1)[:, None] + np.sum(B * B, 1)[None, :] - 2 * A @ B.T
    return sf2 * np.exp(-0.5 * np.maximum(d2, 0.0))


def gp_weights(X, Y, hyp):
    """beta (N, E) = K_a^-1 y_a and iK (E, N, N) = K_a^-1, K_a = k_a(X, X) + sn_a^2 I."""
    X, Y, hyp = np.asarray(X, float), np.asarray(Y, float), np.asarray(hyp, float)
    N, D = X.shape
    E = hyp.shape[1]
    Y = Y.reshape(N, E)
    beta, iK = np.empty((N, E)), np.empty((E, N, N))
    for a in range(E):
        K = se_kernel(X, X, np.exp(hyp[:D, a]), np.exp(2 * hyp[D, a]))
        K[np.diag_indices(N)] += np.exp(2 * hyp[D + 1, a])
        cK = cholesky(K, lower=True)
        iK[a] = cho_solve((cK, True), np.eye(N))
        beta[:, a] = cho_solve((cK, True), Y[:, a])
    return beta, iK


def gp_mean_var(xs, X, beta, iK, hyp):
    """Posterior mean (n, E) and latent variance (n, E) at deterministic inputs xs (n, D).

    The variance is sf_a^2 - k^T iK_a k (no noise); pass iK=None for the mean only (var None).
    """
    xs, X, hyp = np.atleast_2d(np.asarray(xs, float)), np.asarray(X, float), np.asarray(hyp)
    D, E = X.shape[1], hyp.shape[1]
    mean = np.empty((xs.shape[0], E))
    var = None if iK is None else np.empty((xs.shape[0], E))
    for a in range(E):
        sf2 = np.exp(2 * hyp[D, a])
        k = se_kernel(xs, X, np.exp(hyp[:D, a]), sf2)
        mean[:, a] = k @ beta[:, a]
        if iK is not None:
            var[:, a] = sf2 - np.sum((k @ iK[a]) * k, 1)
    return mean, var


def gp_moments(m, S, X, beta, iK, hyp, latent_var: bool = True):
    """Exact moments of E independent SE-ARD GPs at x ~ N(m, S) (PILCO gp0 / gp2).

    m (D,), S (D, D), X (N, D), beta (N, E), iK (E, N, N) (ignored, may be None, if
    latent_var is False), hyp (D+2, E). Returns M (E,), S_y (E, E), C (D, E).

    latent_var=True (gp0): S_y is the covariance of the latent f, including
    sf_a^2 - tr(iK_a Q_aa) on the diagonal. latent_var=False (gp2, the posterior mean
    function as a deterministic map): no such term, GP2_JITTER on the diagonal instead.
    """
    m, S = _vec(m), _sym(S)
    X, beta, hyp = np.asarray(X, float), np.asarray(beta, float), np.asarray(hyp, float)
    N, D = X.shape
    E = beta.shape[1]
    ell = np.exp(hyp[:D])  # (D, E)
    sf2 = np.exp(2 * hyp[D])  # (E,)
    nu = X - m  # (N, D)
    I = np.eye(D)

    # 1. mean and input-output factor. With L = Lambda_a^-1/2 and A = L S L + I:
    #    |S Lambda^-1 + I| = |A|, (S + Lambda)^-1 = L A^-1 L (both symmetric forms).
    M, C = np.empty(E), np.empty((D, E))
    logk = np.empty((E, N))  # log k_a(x_i, m)
    for a in range(E):
        L = 1.0 / ell[:, a]
        cA = cholesky(L[:, None] * S * L[None, :] + I, lower=True)
        nuL = nu * L  # (N, D)
        t = cho_solve((cA, True), nuL.T)  # A^-1 L nu^T, (D, N)
        quad = np.sum(nuL.T * t, 0)  # nu_i^T (S + Lambda)^-1 nu_i
        q = sf2[a] * np.exp(-0.5 * quad - np.sum(np.log(np.diag(cA))))
        bq = beta[:, a] * q
        M[a] = np.sum(bq)
        C[:, a] = L * (t @ bq)  # (S + Lambda)^-1 nu^T (beta * q)
        logk[a] = np.log(sf2[a]) - 0.5 * np.sum(nuL * nuL, 1)

    # 2. second moments. With s = sqrt(diag(Lambda_a^-1 + Lambda_b^-1)), Rs = s S s + I:
    #    |R| = |Rs| and R^-1 S = s^-1 T s^-1, T = Rs^-1 (s S s) symmetric, so
    #    z^T R^-1 S z = zeta^T T zeta with zeta = z / s = ua_i + ub_j.
    Sy = np.empty((E, E))
    for a in range(E):
        for b in range(a, E):
            ia, ib = ell[:, a] ** -2, ell[:, b] ** -2
            s = np.sqrt(ia + ib)
            Ss = s[:, None] * S * s[None, :]
            cR = cholesky(Ss + I, lower=True)
            T = _sym(cho_solve((cR, True), Ss))
            ua, ub = nu * (ia / s), nu * (ib / s)  # (N, D)
            uaT, ubT = ua @ T, ub @ T
            expo = (
                (logk[a] + 0.5 * np.sum(uaT * ua, 1))[:, None]
                + (logk[b] + 0.5 * np.sum(ubT * ub, 1))[None, :]
                + uaT @ ub.T
                - np.sum(np.log(np.diag(cR)))
            )
            Q = np.exp(expo)  # (N, N)
            Sy[a, b] = beta[:, a] @ Q @ beta[:, b] - M[a] * M[b]
            if a == b:
                if latent_var:
                    Sy[a, a] += sf2[a] - np.sum(iK[a] * Q)  # Q_aa symmetric
                else:
                    Sy[a, a] += GP2_JITTER
            Sy[b, a] = Sy[a, b]
    return M, _sym(Sy), C


# ---- 4. RBF policy ---------------------------------------------------------------------
def _policy_hyp(log_ls) -> np.ndarray:
    log_ls = np.asarray(log_ls, float)
    U = log_ls.shape[1]
    return np.vstack([log_ls, np.zeros((1, U)), np.full((1, U), np.log(POLICY_NOISE_STD))])


def rbf_policy_mean(xs, centres, targets, log_ls, u_max=None):
    """Deterministic policy at inputs xs (n, P): the pseudo-GP mean v (n, U), squashed if
    u_max is given (u = u_max (9 sin v + sin 3v)/8)."""
    hyp = _policy_hyp(log_ls)
    beta, _ = gp_weights(centres, targets, hyp)
    v, _ = gp_mean_var(xs, centres, beta, None, hyp)
    if u_max is None:
        return v
    u_max = _vec(u_max)
    return u_max * (9 * np.sin(v) + np.sin(3 * v)) / 8


def rbf_policy(m, S, centres, targets, log_ls, u_max):
    """RBF policy, squashed: moments of u = squash(v(x)), x ~ N(m, S).

    m (P,), S (P, P), centres (nc, P), targets (nc, U), log_ls (P, U), u_max (U,).
    v(x) is the posterior mean of a GP with inputs centres, targets targets, signal std 1,
    noise std 0.01 (gp2 moments, with jitter). Returns M (U,), S_y (U, U), C (P, U).
    """
    hyp = _policy_hyp(log_ls)
    beta, _ = gp_weights(centres, targets, hyp)
    Mv, Sv, Cv = gp_moments(m, S, centres, beta, None, hyp, latent_var=False)
    Mu, Su, Cu = squash(Mv, Sv, u_max)
    return Mu, Su, Cv @ Cu


# ---- 5. saturating cost ----------------------------------------------------------------
def sat_cost(m, S, Q, z, widths):
    """Saturating cost c = mean_k [1 - exp(-(x - z)^T Q (x - z) / (2 w_k^2))], x ~ N(m, S).

    m, z (D,), S, Q (D, D) (Q PSD, may be rank deficient), widths (K,).
    Returns E[c] (scalar), Var[c] (scalar, exact for the average, clipped at 0),
    C (D,) = S^-1 Cov[x, c].

    Symmetric form: Q = G^T G (G from an eigen-decomposition), for W = r Q with Gr = sqrt(r) G:
    det(I + S W) = det(B), B = I + Gr S Gr^T, and W (I + S W)^-1 = Gr^T B^-1 Gr.
    """
    m, S, z = _vec(m), _sym(S), _vec(z)
    widths = _vec(widths)
    lam, V = np.linalg.eigh(_sym(Q))
    G = np.sqrt(np.maximum(lam, 0.0))[:, None] * V.T
    r = m - z
    I = np.eye(G.shape[0])

    def expect_exp(rate):
        """E[exp(-rate (x-z)^T Q (x-z) / 2)] and W (I + S W)^-1 (m - z), W = rate Q."""
        Gr = np.sqrt(rate) * G
        cB = cholesky(I + Gr @ S @ Gr.T, lower=True)
        g = Gr @ r
        y = solve_triangular(cB, g, lower=True)
        Ee = np.exp(-0.5 * (y @ y) - np.sum(np.log(np.diag(cB))))
        return Ee, Gr.T @ cho_solve((cB, True), g)

    rates = widths**-2
    K = rates.size
    Ek = np.empty(K)
    Cc = np.zeros(m.size)
    for k in range(K):
        Ek[k], Wr = expect_exp(rates[k])
        Cc += Ek[k] * Wr / K  # S^-1 Cov[x, e_k] = -E[e_k] W (I + S W)^-1 (m - z)
    var = 0.0
    for k in range(K):
        for j in range(K):
            var += expect_exp(rates[k] + rates[j])[0] - Ek[k] * Ek[j]
    return 1.0 - np.mean(Ek), max(var / K**2, 0.0), Cc


# ---- 6. one step of the long-term prediction ------------------------------------------
def augment_moments(m, S, problem):
    """Joint Gaussian of the augmented state y = [x; sin/cos of the angles].

    m (D0,), S (D0, D0) -> M1 (D1,), S1 (D1, D1) with Cov[x, trig] = S C_trig.
    """
    m, S = _vec(m), _sym(S)
    Mt, St, Ct = trig(m, S, problem.angle_idx)
    SC = S @ Ct
    return np.concatenate([m, Mt]), _sym(np.block([[S, SC], [SC.T, St]]))


def _as_policy(policy, problem) -> Callable:
    """A policy callable (m, S) -> (M, S_y, C); a dict of RBF parameters is wrapped."""
    if callable(policy):
        return policy
    u_max = np.asarray(problem.u_max, float)

    def pol(mp, Sp):
        return rbf_policy(mp, Sp, policy["centres"], policy["targets"], policy["log_ls"], u_max)

    return pol


def propagate(m, S, problem, gp: dict, policy, obs_var=None):
    """One step of moment matching, x_t ~ N(m, S) -> x_{t+1} ~ N(M, S_next).

    m (D0,), S (D0, D0); gp = dict(X (N, D), beta (N, E), iK (E, N, N), hyp (D+2, E)) of the
    dynamics GP on inputs [y[policy_idx]; u] with targets x_{t+1} - x_t; policy is a callable
    (m_p (P,), S_p (P, P)) -> (M_u, S_u, C_u) or a dict(centres, targets, log_ls) of the RBF
    policy. Returns M (D0,), S_next (D0, D0). obs_var (D0,): the policy acts on x + e,
    e ~ N(0, diag(obs_var)); its input is then y_pi of N(m, S + diag(obs_var)), and Cov[y, u]
    uses the latent Cov[y, y_pi]. None: no observation noise anywhere.
    """
    m, S = _vec(m), _sym(S)
    D0, D1 = problem.n_state, problem.n_aug
    pi = list(problem.policy_idx)
    U = problem.n_actions
    # (a) augment: joint over [x; trig]
    M1, S1 = augment_moments(m, S, problem)
    # (b) policy on y[pi]; Cov[y, u] = Cov[y, y_pi] C_u
    Mn, Sn = (M1, S1) if obs_var is None else augment_moments(m, S + np.diag(obs_var), problem)
    Mu, Su, Cu = _as_policy(policy, problem)(Mn[pi], Sn[np.ix_(pi, pi)])
    Syu = S1[:, pi] @ Cu
    M2 = np.concatenate([M1, Mu])
    S2 = np.block([[S1, Syu], [Syu.T, Su]])
    # (c) dynamics GP on [y[pi]; u]; Cov[[y; u], delta] = Cov[[y; u], gp_in] C_gp
    gi = pi + list(range(D1, D1 + U))
    Md, Sd, Cd = gp_moments(
        M2[gi], S2[np.ix_(gi, gi)], gp["X"], gp["beta"], gp["iK"], gp["hyp"], latent_var=True
    )
    Sxd = (S2[:, gi] @ Cd)[:D0]  # Cov[x, delta]
    # (d) x_{t+1} = x_t + delta
    return m + Md, _sym(S + Sd + Sxd + Sxd.T)


# ---- 7. policy parameters and the rollout objective ------------------------------------
def pack_theta(centres, targets, log_ls) -> np.ndarray:
    """theta = [centres (nc, P); targets (nc, U); log_ls (P, U)], each row-major, 1-D."""
    return np.concatenate([np.ravel(centres), np.ravel(targets), np.ravel(log_ls)]).astype(float)


def unpack_theta(theta, n_centres: int, n_in: int, n_out: int):
    """Inverse of :func:`pack_theta`: -> centres (nc, P), targets (nc, U), log_ls (P, U)."""
    theta = _vec(theta)
    nc, P, U = n_centres, n_in, n_out
    sizes = np.cumsum([nc * P, nc * U, P * U])
    if theta.size != sizes[-1]:
        raise ValueError(
            f"theta has {theta.size} entries, expected {sizes[-1]} = "
            f"nc*P + nc*U + P*U with nc={nc}, P={P}, U={U}"
        )
    c, t, ll = np.split(theta, sizes[:-1])
    return c.reshape(nc, P), t.reshape(nc, U), ll.reshape(P, U)


def logdet_psd(Sigma) -> float:
    """ln|Sigma| from the Cholesky factor of (Sigma + Sigma^T)/2 + LOGDET_FLOOR * I."""
    A = _sym(Sigma) + LOGDET_FLOOR * np.eye(len(Sigma))
    return 2.0 * float(np.sum(np.log(np.diag(cholesky(A, lower=True)))))


def rollout_cost(
    theta,
    problem,
    gp: dict,
    m0=None,
    S0=None,
    H: int | None = None,
    alpha: float = 0.0,
    n_centres: int | None = None,
    noisy_input: bool = False,
) -> dict:
    """Long-term prediction over H steps and the objective J.

    theta (n_params,) packed RBF policy parameters (see :func:`pack_theta`); m0 (D0,), S0
    (D0, D0) default to the problem's; H defaults to problem.horizon, n_centres to
    problem.n_centres. For t = 1..H (the initial state is not counted) the cost sees the
    augmented state distribution of x_t.

    Returns a dict with J = sum_t E[c_t] - alpha sum_t ln|Sigma_t| (alpha > 0 rewards
    entropy), cost_mean (H,), cost_var (H,), logdet (H,), M (H, D0), Sigma (H, D0, D0).
    ``noisy_input``: the policy acts on observations with noise variance sn^2 / 2 per state
    (sn: the GP's noise std per output).
    """
    m = problem.m0 if m0 is None else _vec(m0)
    S = problem.S0 if S0 is None else _sym(S0)
    H = problem.horizon if H is None else int(H)
    nc = problem.n_centres if n_centres is None else int(n_centres)
    centres, targets, log_ls = unpack_theta(theta, nc, problem.n_policy_in, problem.n_actions)
    u_max = np.asarray(problem.u_max, float)
    # the policy's pseudo-GP weights depend on theta only: compute them once
    hyp_pol = _policy_hyp(log_ls)
    beta_pol, _ = gp_weights(centres, targets, hyp_pol)

    def policy(mp, Sp):
        Mv, Sv, Cv = gp_moments(mp, Sp, centres, beta_pol, None, hyp_pol, latent_var=False)
        Mu, Su, Cu = squash(Mv, Sv, u_max)
        return Mu, Su, Cv @ Cu

    Qc, z, widths = problem.cost_Q(), np.asarray(problem.cost_target), problem.cost_widths
    D0 = problem.n_state
    out_M, out_S = np.empty((H, D0)), np.empty((H, D0, D0))
    cm, cv, ld = np.empty(H), np.empty(H), np.empty(H)
    obs_var = np.exp(2 * np.asarray(gp["hyp"])[-1]) / 2 if noisy_input else None
    for t in range(H):
        m, S = propagate(m, S, problem, gp, policy, obs_var)
        out_M[t], out_S[t] = m, S
        cm[t], cv[t], _ = sat_cost(*augment_moments(m, S, problem), Qc, z, widths)
        ld[t] = logdet_psd(S)
    J = float(np.sum(cm) - alpha * np.sum(ld))
    return dict(J=J, cost_mean=cm, cost_var=cv, logdet=ld, M=out_M, Sigma=out_S)


__all__ = [
    "GP2_JITTER",
    "LOGDET_FLOOR",
    "POLICY_NOISE_STD",
    "augment_moments",
    "gp_mean_var",
    "gp_moments",
    "gp_weights",
    "logdet_psd",
    "pack_theta",
    "propagate",
    "rbf_policy",
    "rbf_policy_mean",
    "rollout_cost",
    "sat_cost",
    "se_kernel",
    "squash",
    "trig",
    "unpack_theta",
]
