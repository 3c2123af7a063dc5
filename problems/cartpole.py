"""Cart pole (scenarios.md): ODE state [x, xd, thd, th], th = 0 hanging down, target upright."""

from __future__ import annotations

import casadi as ca
import numpy as np

from .base import Problem

M_CART, M_POLE, L_POLE, B_FRICTION, G = 0.5, 0.5, 0.5, 0.1, 9.82


def ode(x, u, M=M_CART, m=M_POLE, l=L_POLE, b=B_FRICTION, g=G):
    """xdot (4,) for state x = [x, xd, thd, th] (4,) and force u (1,)."""
    xd, thd, th = x[1], x[2], x[3]
    f = u[0]
    s, c = ca.sin(th), ca.cos(th)
    xdd = (2 * m * l * thd**2 * s + 3 * m * g * s * c + 4 * f - 4 * b * xd) / (
        4 * (M + m) - 3 * m * c**2
    )
    thdd = (-3 * m * l * thd**2 * s * c - 6 * (M + m) * g * s - 6 * (f - b * xd) * c) / (
        4 * l * (M + m) - 3 * m * l * c**2
    )
    return ca.vertcat(xd, xdd, thdd, thd)


def energy(x, M=M_CART, m=M_POLE, l=L_POLE, g=G):
    """Total energy; conserved when u = b = 0."""
    xd, thd, th = x[1], x[2], x[3]
    return (M + m) * xd**2 / 2 + m * l**2 * thd**2 / 6 + m * l * (xd * thd - g) * ca.cos(th) / 2


def draw(x) -> np.ndarray:
    """Cart and pole tip (2, 2) at state x (pole hangs down at th = 0)."""
    px, th = x[0], x[3]
    return np.array([[px, 0.0], [px + L_POLE * np.sin(th), -L_POLE * np.cos(th)]])


L_COST = 0.5
CARTPOLE = Problem(
    name="cartpole",
    state_names=("x", "xd", "thd", "th"),
    angle_idx=(3,),
    action_names=("u",),
    u_max=(10.0,),
    dt=0.10,
    horizon=40,
    mu0=(0.0, 0.0, 0.0, 0.0),
    s0_std=(0.1, 0.1, 0.1, 0.1),
    # augmented y = [x, xd, thd, th, sin th, cos th]; tip = (x + l sin th, -l cos th), target (0, l)
    cost_C=((1.0, 0.0, 0.0, 0.0, L_COST, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, L_COST)),
    cost_target=(0.0, 0.0, 0.0, 3.141592653589793, 0.0, -1.0),
    cost_widths=(0.25,),
    n_centres=100,
    n_inducing=300,
    ode=ode,
    energy=energy,
    draw=draw,
    default_alpha=0.3,  # paper section 4.3
    constants=(("M", M_CART), ("m", M_POLE), ("l", L_POLE), ("b", B_FRICTION), ("g", G)),
    description="cart pole swing-up: force on the cart, pendulum from hanging to upright",
)
