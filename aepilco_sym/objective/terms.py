"""The terms of J (paper Eq. 12): the per-step stage (expected cost and ln|Sigma_t|) and the
weighted exploration term.

    J(theta) = sum_t E[c(x_t)] + exploration_term(sum_t ln|Sigma_t|, alpha, literal_sign)

The default reading rewards entropy (-alpha sum ln|Sigma_t|); ``literal_sign`` is Eq. 12 as
printed (+alpha sum ln|Sigma_t|, with J minimised). README, "Sign convention".
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ..blocks.cost import saturating_cost_moments
from ..blocks.linalg import spd_logdet
from ..blocks.trig import trig_moments


@cache
def stage_function(problem) -> ca.Function:
    """SX Function ``stage(m, S, Cc, z) -> (Ec, Vc, logdet)`` for one predicted state x_t."""
    D0 = problem.n_state
    m, S = ca.SX.sym("m", D0), ca.SX.sym("S", D0, D0)
    K = len(problem.cost_C)
    Cc, z = ca.SX.sym("Cc", K, problem.n_aug), ca.SX.sym("z", problem.n_aug)
    Mt, St, Ct = trig_moments(m, S, problem.angle_idx)
    q = S @ Ct
    my = ca.vertcat(m, Mt)
    Sy = ca.vertcat(ca.horzcat(S, q), ca.horzcat(q.T, St))
    Ec, Vc, _ = saturating_cost_moments(my, Sy, Cc, z, problem.cost_widths)
    ld = spd_logdet(D0)(S)
    return ca.Function("stage", [m, S, Cc, z], [Ec, Vc, ld], ["m", "S", "Cc", "z"],
                       ["Ec", "Vc", "logdet"])


def exploration_term(sum_logdet, alpha, literal_sign: bool = False):
    """-alpha * sum_t ln|Sigma_t| (alpha > 0 rewards entropy), or +alpha * ... with
    ``literal_sign``; MX or SX scalars."""
    sign = 1.0 if literal_sign else -1.0
    return sign * alpha * sum_logdet
