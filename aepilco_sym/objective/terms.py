"""The terms of J (paper Eq. 12 and the scale-free variants): the per-step stage (expected cost
and ln|Sigma_t|), the per-step information gain and the weighted exploration term.

    J(theta) = sum_t E[c(x_t)] + exploration_term(mode, ...)

Modes (``EXPLORATION_MODES``), with alpha > 0 rewarding exploration:

* ``paper``: -alpha sum_t ln|Sigma_t| (Eq. 12 read as the text says); ``literal_sign`` is Eq. 12
  as printed (+alpha sum_t ln|Sigma_t|, J minimised). README, "Sign convention".
* ``normalised``: -alpha / (H D0) sum_t ln|Sigma_t|, the paper's term per step and state
  dimension (nats per dimension); the numeric Objective measures it from its value at the
  search's start policy (``Objective.with_reference``), so alpha means the same on every system.
* ``info-gain``: -alpha sum_t I_t with I_t = sum_a 1/2 ln(1 + V_a,t / sn_a^2), V_a,t =
  E[var f_a] at step t's GP input distribution: dimensionless, >= 0, zero where the model is
  certain (notebooks/06_information_gain.py derives it).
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


#: Exploration terms J can carry (module docstring).
EXPLORATION_MODES = ("paper", "normalised", "info-gain")


@cache
def info_gain_function(E: int) -> ca.Function:
    """SX Function ``info_gain(V, log_sn) -> I``: I = sum_a 1/2 ln(1 + V_a / sn_a^2) for the
    expected posterior variances V (E,) and log noise stds log_sn (E,). V is floored at 0 (it
    is sf^2 - tr(iK Q), which round-off can push just below 0 where the model is certain)."""
    V, lsn = ca.SX.sym("V", E), ca.SX.sym("log_sn", E)
    info = ca.sum1(0.5 * ca.log1p(ca.fmax(V, 0) * ca.exp(-2 * lsn)))
    return ca.Function("info_gain", [V, lsn], [info], ["V", "log_sn"], ["I"])


def exploration_term(mode: str, sum_logdet, sum_info, alpha, *, literal_sign: bool = False,
                     H: int = 1, D0: int = 1):
    """The weighted exploration term of ``mode`` (EXPLORATION_MODES) from sum_t ln|Sigma_t| and
    sum_t I_t (MX or SX scalars); alpha > 0 rewards exploration, except ``paper`` with
    ``literal_sign`` (Eq. 12 as printed)."""
    if mode == "info-gain":
        if literal_sign:
            raise ValueError("literal_sign is a reading of the paper's term, not of 'info-gain'")
        return -alpha * sum_info
    sign = 1.0 if literal_sign else -1.0
    if mode == "paper":
        return sign * alpha * sum_logdet
    if mode == "normalised":
        return sign * alpha * sum_logdet / (H * D0)
    raise ValueError(f"exploration must be one of {EXPLORATION_MODES}, got {mode!r}")
