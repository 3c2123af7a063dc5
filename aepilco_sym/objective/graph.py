"""The AEPILCO objective over the horizon (paper Eq. 12) as CasADi Functions.

    J(theta) = sum_{t=1..H} E[c(x_t)]  -  alpha * sum_{t=1..H} ln|Sigma_t|      (default)
    J(theta) = sum_{t=1..H} E[c(x_t)]  +  alpha * sum_{t=1..H} ln|Sigma_t|      (literal_sign)

The default reads the paper's text (the entropy term is maximised, a larger alpha explores
more): alpha > 0 *rewards* predicted state entropy. ``literal_sign=True`` is Eq. 12 exactly as
printed, with J minimised (alpha > 0 then penalises spread). ln|Sigma_t| comes from a Cholesky
factor of the symmetrised Sigma_t with pivots floored at blocks.linalg.PIVOT_FLOOR.
The initial state is not counted (as in the original package).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca

from .constraints import ConstraintGraph
from .propagate import gp_data_symbols, step_function
from .terms import EXPLORATION_MODES, exploration_term, info_gain_function, stage_function

HORIZON_MODES = ("inline", "call")
INPUT_NAMES = ("theta", "m0", "S0", "X", "beta", "iK", "hyp", "Cc", "z", "alpha")


@dataclass(frozen=True)
class ObjectiveFunctions:
    """The compiled pieces of one objective: breakdown and value+gradient Functions."""

    breakdown: ca.Function  # inputs INPUT_NAMES -> J, Ec (H,), Vc (H,), logdet (H,), M, Sigma,
    # info (H,)
    value_grad: ca.Function  # inputs INPUT_NAMES -> J, dJ/dtheta (n_params,)
    H: int
    n_params: int
    #: with n_constraints > 0: the chance-constraint Functions on the same graph
    constraints: ConstraintGraph | None = None


@lru_cache(maxsize=8)  # data are inputs: trials with the same shapes reuse the graph
def build_objective(problem, policy, N: int, H: int, *, backend: str = "graph",
                    horizon_mode: str = "inline", literal_sign: bool = False,
                    exploration: str = "paper", n_constraints: int = 0,
                    noisy_input: bool = False) -> ObjectiveFunctions:
    """Build J for ``problem`` with ``policy`` and N GP points (or inducing inputs).

    ``exploration``: the term alpha weights (terms.EXPLORATION_MODES); every mode's breakdown
    gives both ln|Sigma_t| and the information gain I_t per step.
    ``backend``: 'graph' or 'compiled' (blocks/gp_moments.py).
    ``horizon_mode``: 'inline' inlines the H step calls into one graph (cheapest gradient,
    more memory); 'call' keeps them as call nodes of one ``propagate_step`` Function.
    Output M is (D0, H) (column t-1 = mean of x_t); Sigma is (D0, D0*H), blocks side by side.
    ``n_constraints`` > 0 adds ``constraints`` (objective/constraints.py): the margins of that
    many chance constraints on the same horizon graph (0: J's Functions only, as before).
    ``noisy_input``: the policy acts on observations x + e, e ~ N(0, diag(sn^2 / 2))
    (objective/propagate.py, step 2); off reproduces the original package's optimiser.
    """
    if horizon_mode not in HORIZON_MODES:
        raise ValueError(f"horizon_mode must be one of {HORIZON_MODES}, got {horizon_mode!r}")
    if exploration not in EXPLORATION_MODES:
        raise ValueError(f"exploration must be one of {EXPLORATION_MODES}, got {exploration!r}")
    D0, E = problem.n_state, problem.n_state
    theta = ca.MX.sym("theta", policy.n_params)
    m0, S0 = ca.MX.sym("m0", D0), ca.MX.sym("S0", D0, D0)
    gp, _ = gp_data_symbols(N, problem.n_gp_in, E)
    K = len(problem.cost_C)
    Cc, z = ca.MX.sym("Cc", K, problem.n_aug), ca.MX.sym("z", problem.n_aug)
    alpha = ca.MX.sym("alpha")

    pol = policy.prepare(theta)
    # iK only enters tr(iK Q): stopping its derivative spares the reverse pass H * E slice
    # adjoints of an N x N*E matrix. J is still differentiable in theta, m0, S0, X, beta, hyp.
    gp_used = [gp[0], gp[1], ca.no_grad(gp[2]), gp[3]]
    ins = [theta, m0, S0, *gp, Cc, z, alpha]

    inline = horizon_mode == "inline"
    # J's own chain carries V only where J needs it, so the paper's term keeps the graph (and
    # the numbers) it always had; elsewhere I_t comes from a probe, a call node on the same
    # (m, S) that only the breakdown (once per trial) evaluates
    step = step_function(problem, policy, N, backend, exploration == "info-gain",
                         noisy_input)
    probe = step if exploration == "info-gain" else step_function(problem, policy, N,
                                                                     backend, True, noisy_input)
    stage = stage_function(problem)
    info_gain = info_gain_function(E)
    log_sn = gp[3][problem.n_gp_in + 1, :].T
    m, S = m0, S0
    Ec, Vc, LD, Ms, Ss, Info = [], [], [], [], [], []
    for _ in range(H):
        args = [m, S, *pol, *gp_used]
        out = step.call(args, inline, False)
        V = out[2] if probe is step else probe.call(args, False, False)[2]
        m, S = out[:2]
        e, v, ld = stage(m, S, Cc, z)
        for lst, x in ((Ec, e), (Vc, v), (LD, ld), (Ms, m), (Ss, S),
                       (Info, info_gain(V, log_sn))):
            lst.append(x)
    Ec, Vc, LD, Info = (ca.vertcat(*x) for x in (Ec, Vc, LD, Info))
    J = ca.sum1(Ec) + exploration_term(exploration, ca.sum1(LD), ca.sum1(Info), alpha,
                                       literal_sign=literal_sign, H=H, D0=D0)
    breakdown = ca.Function("objective_breakdown", ins,
                            [J, Ec, Vc, LD, ca.horzcat(*Ms), ca.horzcat(*Ss), Info],
                            list(INPUT_NAMES), ["J", "Ec", "Vc", "logdet", "M", "Sigma", "info"])
    value_grad = ca.Function("objective_value_grad", ins, [J, ca.gradient(J, theta)],
                             list(INPUT_NAMES), ["J", "dJ_dtheta"])
    cons = None
    if n_constraints:
        cons = ConstraintGraph(ins, list(INPUT_NAMES), theta, J, Ms, Ss, problem,
                               int(n_constraints))
    return ObjectiveFunctions(breakdown, value_grad, H, policy.n_params, cons)
