"""The four benchmark systems against scenarios.md: settings, physics, cost layout."""

from __future__ import annotations

import dataclasses
import functools
import math

import casadi as ca
import numpy as np
import pytest

from aepilco_sym import plant, problems

get_problem = problems.get_problem

NAMES = ("cartpole", "pendubot", "double_pendulum", "cart_double_pendulum")
PI = math.pi

# State at which each system is upright (the cost target), hanging and "far" (hanging, cart off).
UPRIGHT = {
    "cartpole": [0.0, 0.0, 0.0, PI],
    "pendubot": [0.0, 0.0, 0.0, 0.0],
    "double_pendulum": [0.0, 0.0, 0.0, 0.0],
    "cart_double_pendulum": [0.0] * 6,
}
FAR = {
    "cartpole": [2.0, 0.0, 0.0, 0.0],
    "pendubot": [0.0, 0.0, PI, PI],
    "double_pendulum": [0.0, 0.0, PI, PI],
    "cart_double_pendulum": [3.0, 0.0, 0.0, 0.0, PI, PI],
}
# ODE keyword arguments that switch friction off (only the cart systems have any).
NO_FRICTION = {"cartpole": {"b": 0.0}, "cart_double_pendulum": {"b": 0.0}}


def spec_d2(name: str, x: np.ndarray) -> np.ndarray:
    """The squared distances of scenarios.md, written out independently of cost_C."""
    if name == "cartpole":
        l = 0.5
        xc, th = x[..., 0], x[..., 3]
        return (xc + l * np.sin(th)) ** 2 + (-l * np.cos(th) - l) ** 2
    if name in ("pendubot", "double_pendulum"):
        l1 = l2 = 0.5
        t1, t2 = x[..., 2], x[..., 3]
        return (l1 * np.sin(t1) + l2 * np.sin(t2)) ** 2 + (
            l1 * (np.cos(t1) - 1) + l2 * (np.cos(t2) - 1)
        ) ** 2
    c1 = c2 = 1.0
    xc, t1, t2 = x[..., 0], x[..., 4], x[..., 5]
    return (xc - c1 * np.sin(t1) - c2 * np.sin(t2)) ** 2 + (
        c1 * (np.cos(t1) - 1) + c2 * (np.cos(t2) - 1)
    ) ** 2


def random_states(p, rng, n):
    """(n, D0) states spread over several revolutions and moderate velocities."""
    return rng.uniform(-7.0, 7.0, size=(n, p.n_state))


# ---- registry and settings table ---------------------------------------------------------


def test_registry_has_all_four():
    assert tuple(problems.PROBLEMS) == NAMES
    for name in NAMES:
        assert get_problem(name).name == name
    with pytest.raises(ValueError, match="acrobot"):
        get_problem("acrobot")


SETTINGS = {
    # name: (dt, H, u_max, mu0, s0_std, cost width, n_centres, n_inducing, horizon seconds)
    "cartpole": (0.10, 40, (10.0,), (0, 0, 0, 0), (0.1,) * 4, 0.25, 100, 300, 4.0),
    "pendubot": (0.05, 60, (3.5,), (0, 0, PI, PI), (0.1, 0.1, 0.01, 0.01), 0.25, 150, 300, 3.0),
    "double_pendulum": (
        0.10,
        30,
        (2.0, 2.0),
        (0, 0, PI, PI),
        (0.1, 0.1, 0.01, 0.01),
        0.5,
        100,
        300,
        3.0,
    ),
    "cart_double_pendulum": (
        0.05,
        100,
        (20.0,),
        (0, 0, 0, 0, PI, PI),
        (0.1,) * 4 + (0.01, 0.01),
        0.5,
        200,
        400,
        5.0,
    ),
}


@pytest.mark.parametrize("name", NAMES)
def test_settings_match_the_table(name):
    p = get_problem(name)
    dt, H, u_max, mu0, s0, width, nc, M, horizon_s = SETTINGS[name]
    assert p.dt == dt and p.horizon == H
    assert p.horizon * p.dt == pytest.approx(horizon_s)
    assert p.u_max == u_max
    np.testing.assert_array_equal(p.m0, mu0)
    np.testing.assert_array_equal(p.s0_std, s0)
    np.testing.assert_allclose(np.diag(p.S0), np.square(s0))
    assert p.cost_widths == (width,)
    assert (p.n_centres, p.n_inducing) == (nc, M)


SHAPES = {
    # name: (D0, U, angle_idx, D1, policy_idx, n_gp_in)
    "cartpole": (4, 1, (3,), 6, (0, 1, 2, 4, 5), 6),
    "pendubot": (4, 1, (2, 3), 8, (0, 1, 4, 5, 6, 7), 7),
    "double_pendulum": (4, 2, (2, 3), 8, (0, 1, 4, 5, 6, 7), 8),
    "cart_double_pendulum": (6, 1, (4, 5), 10, (0, 1, 2, 3, 6, 7, 8, 9), 9),
}


@pytest.mark.parametrize("name", NAMES)
def test_derived_shapes(name):
    p = get_problem(name)
    D0, U, angle_idx, D1, policy_idx, n_gp_in = SHAPES[name]
    assert (p.n_state, p.n_actions, p.angle_idx, p.n_aug) == (D0, U, angle_idx, D1)
    assert p.policy_idx == policy_idx
    assert p.n_policy_in == len(policy_idx)
    assert p.n_gp_in == n_gp_in
    assert len(p.state_names) == D0 and len(p.mu0) == D0 and len(p.s0_std) == D0
    assert len(p.u_max) == U and len(p.action_names) == U
    assert len(p.cost_target) == D1 and all(len(row) == D1 for row in p.cost_C)
    assert p.cost_Q().shape == (D1, D1)
    x = np.zeros((3, D0))
    assert p.augment(x).shape == (3, D1)
    assert p.gp_inputs(x, np.zeros((3, U))).shape == (3, n_gp_in)
    assert p.cost(x).shape == (3,)


# ---- physics ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_energy_conserved_without_input_and_friction(name):
    p = get_problem(name)
    free = dataclasses.replace(p, ode=functools.partial(p.ode, **NO_FRICTION.get(name, {})))
    rng = np.random.default_rng(3)
    x = p.m0 + rng.standard_normal(p.n_state)  # a lively, chaotic start
    zero = np.zeros(p.n_actions)
    ro = plant.simulate(free, x, lambda xo, t: zero, int(round(4.0 / p.dt)), rng)
    E = np.array([float(p.energy(xx)) for xx in ro.x_true])
    assert np.ptp(ro.x_true[:, list(p.angle_idx)], axis=0).max() > 1.0  # it did move
    drift = np.max(np.abs(E - E[0])) / max(abs(E[0]), 1.0)  # energies are O(1 J)
    assert drift < 1e-8


@pytest.mark.parametrize("name", ("cartpole", "cart_double_pendulum"))
def test_friction_dissipates_energy(name):
    """The conservation test is sensitive: with the default friction the energy falls."""
    p = get_problem(name)
    rng = np.random.default_rng(3)
    x = p.m0 + rng.standard_normal(p.n_state)
    ro = plant.simulate(p, x, lambda xo, t: np.zeros(p.n_actions), 40, rng)
    E = np.array([float(p.energy(xx)) for xx in ro.x_true])
    assert E[-1] < E[0] - 1e-3
    assert np.all(np.diff(E) < 1e-9)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("where", ("upright", "hanging"))
def test_upright_and_hanging_are_equilibria(name, where):
    p = get_problem(name)
    x = np.asarray(UPRIGHT[name] if where == "upright" else p.mu0, float)
    xdot = np.asarray(p.ode(x, np.zeros(p.n_actions)), float).ravel()
    np.testing.assert_allclose(xdot, 0.0, atol=1e-12)
    # a small push on the input does move it (the ODE responds to u)
    xdot_u = np.asarray(p.ode(x, 0.1 * np.ones(p.n_actions)), float).ravel()
    assert np.max(np.abs(xdot_u)) > 1e-3


@pytest.mark.parametrize("name", NAMES)
def test_symbolic_and_numeric_rhs_agree(name):
    p = get_problem(name)
    xs, us = ca.SX.sym("x", p.n_state), ca.SX.sym("u", p.n_actions)
    f_sx = ca.Function("f", [xs, us], [p.ode(xs, us)])
    xm, um = ca.MX.sym("x", p.n_state), ca.MX.sym("u", p.n_actions)
    f_mx = ca.Function("f", [xm, um], [p.ode(xm, um)])
    e_sx = ca.Function("e", [xs], [p.energy(xs)])
    rng = np.random.default_rng(0)
    for x in random_states(p, rng, 20):
        u = rng.uniform(-1, 1, p.n_actions) * np.asarray(p.u_max)
        ref = np.asarray(p.ode(x, u), float).ravel()  # plain floats
        np.testing.assert_allclose(np.asarray(p.ode(ca.DM(x), ca.DM(u))).ravel(), ref, rtol=1e-12)
        np.testing.assert_allclose(np.asarray(f_sx(x, u)).ravel(), ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.asarray(f_mx(x, u)).ravel(), ref, rtol=1e-12, atol=1e-12)
        assert float(e_sx(x)) == pytest.approx(float(p.energy(x)), rel=1e-12)
        # state derivative ordering: angle rates are the velocity entries
        for i in p.angle_idx:
            vel = p.state_names.index(p.state_names[i].replace("th", "thd"))
            assert ref[i] == pytest.approx(x[vel], rel=1e-14)


def _two_link_A_r(x, u1, u2, m1=0.5, m2=0.5, l1=0.5, l2=0.5, g=9.82):
    thd1, thd2, th1, th2 = x
    I1, I2 = m1 * l1**2 / 12, m2 * l2**2 / 12
    a12 = m2 * l1 * l2 * np.cos(th1 - th2) / 2
    A = np.array([[l1**2 * (m1 / 4 + m2) + I1, a12], [a12, m2 * l2**2 / 4 + I2]])
    r = np.array(
        [
            g * l1 * np.sin(th1) * (m1 / 2 + m2)
            - m2 * l1 * l2 * thd2**2 * np.sin(th1 - th2) / 2
            + u1,
            m2 * l2 * (l1 * thd1**2 * np.sin(th1 - th2) + g * np.sin(th2)) / 2 + u2,
        ]
    )
    return A, r


def _cdp_A_r(x, u, m1=0.5, m2=0.5, m3=0.5, l2=0.6, l3=0.6, b=0.1, g=9.82):
    _, xd, thd1, thd2, th1, th2 = x
    c1, c2, c12 = np.cos(th1), np.cos(th2), np.cos(th1 - th2)
    s1, s2, s12 = np.sin(th1), np.sin(th2), np.sin(th1 - th2)
    A = np.array(
        [
            [2 * (m1 + m2 + m3), -(m2 + 2 * m3) * l2 * c1, -m3 * l3 * c2],
            [-(3 * m2 + 6 * m3) * c1, (2 * m2 + 6 * m3) * l2, 3 * m3 * l3 * c12],
            [-3 * c2, 3 * l2 * c12, 2 * l3],
        ]
    )
    r = np.array(
        [
            2 * u - 2 * b * xd - (m2 + 2 * m3) * l2 * thd1**2 * s1 - m3 * l3 * thd2**2 * s2,
            (3 * m2 + 6 * m3) * g * s1 - 3 * m3 * l3 * thd2**2 * s12,
            3 * l2 * thd1**2 * s12 + 3 * g * s2,
        ]
    )
    return A, r


@pytest.mark.parametrize("name", ("pendubot", "double_pendulum", "cart_double_pendulum"))
def test_accelerations_solve_the_spec_linear_system(name):
    """The closed-form solve reproduces numpy.linalg.solve(A, r) of the spec's A and r."""
    p = get_problem(name)
    rng = np.random.default_rng(1)
    for x in random_states(p, rng, 20):
        u = rng.uniform(-1, 1, p.n_actions) * np.asarray(p.u_max)
        xdot = np.asarray(p.ode(x, u), float).ravel()
        if name == "cart_double_pendulum":
            A, r = _cdp_A_r(x, u[0])
            np.testing.assert_allclose(xdot[1:4], np.linalg.solve(A, r), rtol=1e-10, atol=1e-10)
            np.testing.assert_allclose(xdot[[0, 4, 5]], x[[1, 2, 3]])
        else:
            u2 = u[1] if name == "double_pendulum" else 0.0
            A, r = _two_link_A_r(x, u[0], u2)
            np.testing.assert_allclose(xdot[:2], np.linalg.solve(A, r), rtol=1e-10, atol=1e-10)
            np.testing.assert_allclose(xdot[2:], x[:2])


def test_pendubot_is_the_double_pendulum_without_second_torque():
    pb, dp = get_problem("pendubot"), get_problem("double_pendulum")
    x = np.array([0.3, -0.2, 0.4, 1.1])
    np.testing.assert_allclose(
        np.asarray(pb.ode(x, [1.5]), float), np.asarray(dp.ode(x, [1.5, 0.0]), float)
    )
    assert not np.allclose(np.asarray(dp.ode(x, [1.5, 0.0])), np.asarray(dp.ode(x, [1.5, 1.0])))


# ---- cost ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_cost_layout_reproduces_spec_distance(name):
    p = get_problem(name)
    rng = np.random.default_rng(2)
    x = random_states(p, rng, 200)
    diff = p.augment(x) - np.asarray(p.cost_target)
    d2_C = np.einsum("ni,ij,nj->n", diff, p.cost_Q(), diff)
    np.testing.assert_allclose(d2_C, spec_d2(name, x), rtol=1e-12, atol=1e-12)
    (w,) = p.cost_widths
    np.testing.assert_allclose(p.cost(x), 1 - np.exp(-spec_d2(name, x) / (2 * w * w)), atol=1e-14)
    # the cost target is the augmented upright state
    np.testing.assert_allclose(
        p.augment(np.asarray(UPRIGHT[name])) @ p.cost_Q(),
        np.asarray(p.cost_target) @ p.cost_Q(),
        atol=1e-15,
    )


@pytest.mark.parametrize("name", NAMES)
def test_cost_zero_at_target_and_one_far_away(name):
    p = get_problem(name)
    assert p.cost(np.asarray(UPRIGHT[name])) == pytest.approx(0.0, abs=1e-14)
    # full revolutions of the angles do not matter
    up2 = np.asarray(UPRIGHT[name], float)
    up2[list(p.angle_idx)] += 2 * PI * np.array([1, -2][: len(p.angle_idx)])
    assert p.cost(up2) == pytest.approx(0.0, abs=1e-12)
    assert p.cost(np.asarray(FAR[name])) == pytest.approx(1.0, abs=1e-3)
    assert p.cost(p.m0) > 0.99  # the start is hanging down, far from the target


def test_cart_double_pendulum_cost_lengths_are_the_reference_ones():
    cdp = problems.cart_double_pendulum
    assert (cdp.C1_COST, cdp.C2_COST) == (1.0, 1.0)
    assert dict(get_problem("cart_double_pendulum").constants)["cost_c1"] == 1.0
