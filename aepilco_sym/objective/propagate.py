"""One step of long-term prediction: p(x_t) -> p(x_{t+1}) by moment matching (PILCO).

Steps, keeping one joint Gaussian over a growing vector (as the original package):
 1. augment x with [sin, cos] of its angles: joint over y = [x; trig(x)]     (blocks/trig.py)
 2. policy on y[policy_idx]: joint over [y; u], Cov[y, u] = Cov[y, y_pi] C_pi        (policy/)
    With ``noisy_input`` the policy sees the observed state x + e, e ~ N(0, diag(sn^2 / 2))
    (sn: the GP's noise std per output; a difference target holds two noisy observations):
    its input is y_pi of N(m, S + diag(sn^2 / 2)), C_pi that input's, and Cov[y, u] keeps
    Cov[y, y_pi] of the latent state (exact for the state entries, Cov[x, x + e] = S). The
    original package's optimiser leaves this out (its propagated.m has it commented out),
    so the default is off; it penalises policies whose gain amplifies observation noise.
 3. GP on g = [y[policy_idx]; u]: delta = x_{t+1} - x_t, Cov[x, delta] = Cov[x, g] C_gp
 4. x_{t+1} = x_t + delta: mean m + M_delta, covariance S + S_delta + Cov[x,delta] + Cov^T.
No observation noise is added to the next-state covariance (as in the original package).
"""

from __future__ import annotations

import casadi as ca

from ..blocks.gp_moments import gp_moments_expr
from ..blocks.trig import trig_function


def _extend(m, S, idx, block, seen=None):
    """Append y = block(m[idx], S[idx, idx]) to the joint Gaussian (m, S); ``seen`` = (mean,
    cov) of the block's input when it sees other than x[idx] (noisy observations): y is then
    taken at it, and Cov[everything, y] = S[:, idx] C keeps the latent S[:, idx]."""
    M, Sy, C = block(*((m[idx], S[idx, idx]) if seen is None else seen))
    q = S[:, idx] @ C  # Cov[everything so far, y]
    return ca.vertcat(m, M), ca.vertcat(ca.horzcat(S, q), ca.horzcat(q.T, Sy))


def policy_joint(m, S, pol_data, log_sn, problem, policy, backend: str = "graph",
                 noisy_input: bool = False):
    """Steps 1-2: the joint Gaussian over [y; u], y = [x; trig(x)]: mean (D1 + U,),
    covariance (D1 + U, D1 + U). m (D0,), S (D0, D0); log_sn (D0,): the GP's log noise std
    per output, used with ``noisy_input`` only (the policy then sees y of the observed state
    x + e, e ~ N(0, diag(sn^2 / 2)), and Cov[y, u] = Cov[y, y_pi] C_pi keeps the latent
    Cov[y, y_pi]: exact for the state entries, as Cov[x, x + e] = S)."""
    D0 = problem.n_state
    trig = trig_function(D0, tuple(problem.angle_idx))
    state = list(range(D0))
    m1, S1 = _extend(m, S, state, trig)
    pi = list(problem.policy_idx)
    seen = None
    if noisy_input:
        mn, Sn = _extend(m, S + ca.diag(ca.exp(2 * log_sn) / 2), state, trig)
        seen = (mn[pi], Sn[pi, pi])
    return _extend(m1, S1, pi, lambda mm, ss: policy.moments(mm, ss, pol_data, backend), seen)


def step_expr(m, S, pol_data, gp_data, problem, policy, backend: str = "graph",
              epistemic: bool = False, noisy_input: bool = False):
    """Symbolic next-state moments m_next (D0,), S_next (D0,D0); with ``epistemic`` also the
    expected posterior variance V (E,) of the GP's latent functions at this step's input
    distribution (blocks.gp_moments_expr); ``noisy_input``: the policy acts on observations
    with the GP's noise (module docstring, step 2). m (D0,), S (D0,D0); gp_data = [X, beta,
    iK, hyp]."""
    D0, D1 = problem.n_state, problem.n_aug
    X, beta, iK, hyp = gp_data
    m2, S2 = policy_joint(m, S, pol_data, hyp[problem.n_gp_in + 1, :].T, problem, policy,
                          backend, noisy_input)
    pi = list(problem.policy_idx)
    gi = pi + list(range(D1, D1 + problem.n_actions))
    Md, Sd, Cd, *V = gp_moments_expr(m2[gi], S2[gi, gi], X, beta, hyp, iK, backend=backend,
                                     epistemic=epistemic)
    Cxd = S2[:D0, gi] @ Cd  # Cov[x_t, delta]
    Sn = S + Sd + Cxd + Cxd.T
    return (m + Md, (Sn + Sn.T) / 2, *V)


def gp_data_symbols(N: int, D: int, E: int):
    """MX symbols [X (N,D), beta (N,E), iK (N, N*E), hyp (D+2,E)] with their names."""
    syms = [ca.MX.sym("X", N, D), ca.MX.sym("beta", N, E), ca.MX.sym("iK", N, N * E),
            ca.MX.sym("hyp", D + 2, E)]
    return syms, ["X", "beta", "iK", "hyp"]


def step_function(problem, policy, N: int, backend: str = "graph",
                  epistemic: bool = False, noisy_input: bool = False) -> ca.Function:
    """Function ``propagate_step(m, S, <policy data>, X, beta, iK, hyp) -> (m_next, S_next)``,
    with ``epistemic`` also V (E,), the expected posterior variance of the latent functions
    (step_expr)."""
    D0 = problem.n_state
    m, S = ca.MX.sym("m", D0), ca.MX.sym("S", D0, D0)
    pol = [ca.MX.sym(n, *shp) for n, shp in zip(policy.data_names, policy.data_shapes(),
                                                   strict=True)]
    gp, gp_names = gp_data_symbols(N, problem.n_gp_in, D0)
    outs = step_expr(m, S, pol, gp, problem, policy, backend, epistemic, noisy_input)
    return ca.Function("propagate_step", [m, S, *pol, *gp], list(outs),
                       ["m", "S", *policy.data_names, *gp_names],
                       ["m_next", "S_next", "V"][:len(outs)])
