"""Double pendulum (scenarios.md): ODE state [thd1, thd2, th1, th2], absolute angles, 0 = upright.

Same two-link chain as the pendubot (equations in pendubot.py), with torques on both joints.
"""

from __future__ import annotations

import math

from .base import Problem
from .pendubot import two_link_energy, two_link_ode, two_link_points

M1, M2, L1, L2, G = 0.5, 0.5, 0.5, 0.5, 9.82


def ode(x, u, m1=M1, m2=M2, l1=L1, l2=L2, g=G):
    """xdot (4,) for state x = [thd1, thd2, th1, th2] (4,) and torques u = [u1, u2] (2,)."""
    return two_link_ode(x, u[0], u[1], m1=m1, m2=m2, l1=l1, l2=l2, g=g)


def energy(x, m1=M1, m2=M2, l1=L1, l2=L2, g=G):
    """Total mechanical energy; conserved when u = 0 (no friction in this model)."""
    return two_link_energy(x, m1=m1, m2=m2, l1=l1, l2=l2, g=g)


def draw(x):
    """Pivot, elbow and tip (3, 2) at state x (0 = upright)."""
    return two_link_points(x, L1, L2)


L1_COST, L2_COST = 0.5, 0.5
DOUBLE_PENDULUM = Problem(
    name="double_pendulum",
    state_names=("thd1", "thd2", "th1", "th2"),
    angle_idx=(2, 3),
    action_names=("u1", "u2"),
    u_max=(2.0, 2.0),
    dt=0.10,
    horizon=30,
    mu0=(0.0, 0.0, math.pi, math.pi),
    s0_std=(0.1, 0.1, 0.01, 0.01),
    # y = [thd1, thd2, th1, th2, s1, c1, s2, c2]; tip relative to the pivot
    # (l1 s1 + l2 s2, l1 c1 + l2 c2), target (0, l1 + l2), i.e. z = augment(upright)
    cost_C=(
        (0.0, 0.0, 0.0, 0.0, L1_COST, 0.0, L2_COST, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0, L1_COST, 0.0, L2_COST),
    ),
    cost_target=(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0),
    cost_widths=(0.5,),
    n_centres=100,
    n_inducing=300,
    ode=ode,
    energy=energy,
    draw=draw,
    default_alpha=0.001,  # paper section 4.3
    constants=(("m1", M1), ("m2", M2), ("l1", L1), ("l2", L2), ("g", G)),
    description="double pendulum swing-up: torques on both joints, from hanging to upright",
)
