"""Pendubot (scenarios.md): ODE state [thd1, thd2, th1, th2], absolute angles, 0 = upright.

Two uniform links (I_i = m_i l_i^2 / 12) hanging from a fixed pivot, torque on the inner joint
only. The two-link equations live here and are shared with the double pendulum.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .base import Problem

M1, M2, L1, L2, G = 0.5, 0.5, 0.5, 0.5, 9.82


def two_link_ode(x, u1, u2, m1=M1, m2=M2, l1=L1, l2=L2, g=G):
    """xdot (4,) of the two-link chain for x = [thd1, thd2, th1, th2] (4,) and torques u1, u2.

    Solves A [th1dd, th2dd] = r in closed form (Cramer's rule); casadi ops only, so SX, MX, DM
    and plain floats all work.
    """
    thd1, thd2, th1, th2 = x[0], x[1], x[2], x[3]
    I1, I2 = m1 * l1**2 / 12, m2 * l2**2 / 12
    dlt = th1 - th2
    a11 = l1**2 * (m1 / 4 + m2) + I1
    a12 = m2 * l1 * l2 * ca.cos(dlt) / 2
    a22 = m2 * l2**2 / 4 + I2
    r1 = g * l1 * ca.sin(th1) * (m1 / 2 + m2) - m2 * l1 * l2 * thd2**2 * ca.sin(dlt) / 2 + u1
    r2 = m2 * l2 * (l1 * thd1**2 * ca.sin(dlt) + g * ca.sin(th2)) / 2 + u2
    det = a11 * a22 - a12 * a12  # > 0: A is a mass matrix
    th1dd = (a22 * r1 - a12 * r2) / det
    th2dd = (a11 * r2 - a12 * r1) / det
    return ca.vertcat(th1dd, th2dd, thd1, thd2)


def two_link_energy(x, m1=M1, m2=M2, l1=L1, l2=L2, g=G):
    """Kinetic + potential energy of the two-link chain (zero potential at the pivot height)."""
    thd1, thd2, th1, th2 = x[0], x[1], x[2], x[3]
    I1, I2 = m1 * l1**2 / 12, m2 * l2**2 / 12
    # centre of link 2 moves with v^2 = l1^2 thd1^2 + l2^2 thd2^2 / 4 + l1 l2 thd1 thd2 cos(th1-th2)
    v2sq = l1**2 * thd1**2 + l2**2 * thd2**2 / 4 + l1 * l2 * thd1 * thd2 * ca.cos(th1 - th2)
    kin = (m1 * l1**2 / 4 + I1) * thd1**2 / 2 + m2 * v2sq / 2 + I2 * thd2**2 / 2
    pot = g * (m1 * l1 / 2 * ca.cos(th1) + m2 * (l1 * ca.cos(th1) + l2 / 2 * ca.cos(th2)))
    return kin + pot


def two_link_points(x, l1=L1, l2=L2) -> np.ndarray:
    """Pivot, elbow and tip (3, 2) of the two-link chain at state x (0 = upright)."""
    th1, th2 = x[2], x[3]
    p1 = np.array([l1 * np.sin(th1), l1 * np.cos(th1)])
    return np.array([[0.0, 0.0], p1, p1 + [l2 * np.sin(th2), l2 * np.cos(th2)]])


def ode(x, u, m1=M1, m2=M2, l1=L1, l2=L2, g=G):
    """xdot (4,) for state x = [thd1, thd2, th1, th2] (4,) and inner-joint torque u (1,)."""
    return two_link_ode(x, u[0], 0.0, m1=m1, m2=m2, l1=l1, l2=l2, g=g)


def energy(x, m1=M1, m2=M2, l1=L1, l2=L2, g=G):
    """Total mechanical energy; conserved when u = 0 (no friction in this model)."""
    return two_link_energy(x, m1=m1, m2=m2, l1=l1, l2=l2, g=g)


L1_COST, L2_COST = 0.5, 0.5
PENDUBOT = Problem(
    name="pendubot",
    state_names=("thd1", "thd2", "th1", "th2"),
    angle_idx=(2, 3),
    action_names=("u",),
    u_max=(3.5,),
    dt=0.05,
    horizon=60,
    mu0=(0.0, 0.0, math.pi, math.pi),
    s0_std=(0.1, 0.1, 0.01, 0.01),
    # y = [thd1, thd2, th1, th2, s1, c1, s2, c2]; tip relative to the pivot
    # (l1 s1 + l2 s2, l1 c1 + l2 c2), target (0, l1 + l2), i.e. z = augment(upright)
    cost_C=(
        (0.0, 0.0, 0.0, 0.0, L1_COST, 0.0, L2_COST, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0, L1_COST, 0.0, L2_COST),
    ),
    cost_target=(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0),
    cost_widths=(0.25,),
    n_centres=150,
    n_inducing=300,
    ode=ode,
    energy=energy,
    draw=two_link_points,
    default_alpha=0.005,  # paper section 4.3
    constants=(("m1", M1), ("m2", M2), ("l1", L1), ("l2", L2), ("g", G)),
    description="pendubot swing-up: torque on the inner joint, both links from hanging to upright",
)
