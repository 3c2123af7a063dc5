"""Cart double pendulum (scenarios.md): ODE state [x, xd, thd1, thd2, th1, th2], 0 = upright.

Cart of mass m1 on a rail with viscous friction b, two uniform links m2, m3 of lengths l2, l3
(absolute angles from upright; a positive angle leans the link towards -x), force u on the cart.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .base import Problem

M1, M2, M3, L2, L3, B_FRICTION, G = 0.5, 0.5, 0.5, 0.6, 0.6, 0.1, 9.82


def _solve3(A, r):
    """x with A x = r for a 3x3 nested list A and 3-list r, by Cramer's rule (any casadi type)."""

    def det3(a):
        return (
            a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
        )

    d = det3(A)  # nonzero: A is the mass matrix with rows scaled by 2, 6/l2, 6/(m3 l3)
    out = []
    for k in range(3):
        Ak = [[r[i] if j == k else A[i][j] for j in range(3)] for i in range(3)]
        out.append(det3(Ak) / d)
    return out


def ode(x, u, m1=M1, m2=M2, m3=M3, l2=L2, l3=L3, b=B_FRICTION, g=G):
    """xdot (6,) for state x = [x, xd, thd1, thd2, th1, th2] (6,) and cart force u (1,)."""
    xd, thd1, thd2, th1, th2 = x[1], x[2], x[3], x[4], x[5]
    f = u[0]
    c1, c2, s1, s2 = ca.cos(th1), ca.cos(th2), ca.sin(th1), ca.sin(th2)
    c12, s12 = ca.cos(th1 - th2), ca.sin(th1 - th2)
    A = [
        [2 * (m1 + m2 + m3), -(m2 + 2 * m3) * l2 * c1, -m3 * l3 * c2],
        [-(3 * m2 + 6 * m3) * c1, (2 * m2 + 6 * m3) * l2, 3 * m3 * l3 * c12],
        [-3 * c2, 3 * l2 * c12, 2 * l3],
    ]
    r = [
        2 * f - 2 * b * xd - (m2 + 2 * m3) * l2 * thd1**2 * s1 - m3 * l3 * thd2**2 * s2,
        (3 * m2 + 6 * m3) * g * s1 - 3 * m3 * l3 * thd2**2 * s12,
        3 * l2 * thd1**2 * s12 + 3 * g * s2,
    ]
    xdd, th1dd, th2dd = _solve3(A, r)
    return ca.vertcat(xd, xdd, th1dd, th2dd, thd1, thd2)


def energy(x, m1=M1, m2=M2, m3=M3, l2=L2, l3=L3, g=G):
    """Total mechanical energy (derived from the model); conserved when u = b = 0.

    Link centres: (x - l2 s1 / 2, l2 c1 / 2) and (x - l2 s1 - l3 s2 / 2, l2 c1 + l3 c2 / 2);
    inertias about the centres m l^2 / 12; zero potential at the rail.
    """
    xd, thd1, thd2, th1, th2 = x[1], x[2], x[3], x[4], x[5]
    c1, c2 = ca.cos(th1), ca.cos(th2)
    v2sq = xd**2 - l2 * xd * thd1 * c1 + l2**2 * thd1**2 / 4
    v3sq = (
        xd**2
        + l2**2 * thd1**2
        + l3**2 * thd2**2 / 4
        - 2 * l2 * xd * thd1 * c1
        - l3 * xd * thd2 * c2
        + l2 * l3 * thd1 * thd2 * ca.cos(th1 - th2)
    )
    kin = (
        m1 * xd**2 / 2
        + m2 * v2sq / 2
        + m3 * v3sq / 2
        + m2 * l2**2 * thd1**2 / 24
        + m3 * l3**2 * thd2**2 / 24
    )
    pot = g * (m2 * l2 / 2 * c1 + m3 * (l2 * c1 + l3 / 2 * c2))
    return kin + pot


# The reference cost uses chain lengths 1, 1 although the links are 0.6 m (scenarios.md, "sic"):
def draw(x) -> np.ndarray:
    """Cart, elbow and tip (3, 2) at state x (links upright at 0, leaning to -x for > 0)."""
    px, th1, th2 = x[0], x[4], x[5]
    p1 = np.array([px - L2 * np.sin(th1), L2 * np.cos(th1)])
    return np.array([[px, 0.0], p1, p1 + [-L3 * np.sin(th2), L3 * np.cos(th2)]])


# it only rescales the geometry; the minimum stays upright. Change here to use the true 0.6, 0.6.
C1_COST, C2_COST = 1.0, 1.0
CART_DOUBLE_PENDULUM = Problem(
    name="cart_double_pendulum",
    state_names=("x", "xd", "thd1", "thd2", "th1", "th2"),
    angle_idx=(4, 5),
    action_names=("u",),
    u_max=(20.0,),
    dt=0.05,
    horizon=100,
    mu0=(0.0, 0.0, 0.0, 0.0, math.pi, math.pi),
    s0_std=(0.1, 0.1, 0.1, 0.1, 0.01, 0.01),
    # y = [x, xd, thd1, thd2, th1, th2, s1, c1, s2, c2];
    # d^2 = (x - c1 s1 - c2 s2)^2 + (c1 (cos1 - 1) + c2 (cos2 - 1))^2, z = augment(upright at x = 0)
    cost_C=(
        (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -C1_COST, 0.0, -C2_COST, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, C1_COST, 0.0, C2_COST),
    ),
    cost_target=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0),
    cost_widths=(0.5,),
    n_centres=200,
    n_inducing=400,
    ode=ode,
    energy=energy,
    draw=draw,
    default_alpha=0.0002,  # paper section 4.3
    constants=(
        ("m1", M1),
        ("m2", M2),
        ("m3", M3),
        ("l2", L2),
        ("l3", L3),
        ("b", B_FRICTION),
        ("g", G),
        ("cost_c1", C1_COST),
        ("cost_c2", C2_COST),
    ),
    description="cart double pendulum swing-up: force on the cart, links from hanging to upright",
)
