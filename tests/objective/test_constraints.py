"""Chance constraints on the predicted states (objective/constraints.py): the declarations,
the margins against the breakdown's moments and the numpy reference, their Jacobian and the
penalty's gradient against finite differences."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import norm

import aepilco_sym as ae
from aepilco_sym.objective.constraints import SMOOTH, TAU, risk_z
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.problems.constraints import resolve_constraints

from conftest import central_fd, rel_err
from reference.numpy_ref import augment_moments
from reference.synthetic import cartpole_gp_data

DATA = Path(__file__).parents[1] / "data" / "cartpole-policy-search.npz"
TIP = ((1.0, 0.0, 0.0, 0.0, 0.5, 0.0), -0.6, 0.6, "tip")  # x + l sin th, l = 0.5


@pytest.fixture(scope="module")
def shared():
    """The shared cart-pole instance (real plant data, N = 200), H = 10, 10 centres, with a
    track limit on x and one on the pole tip (a linear map through sin th)."""
    d = np.load(DATA)
    obj = ae.make_objective(CARTPOLE, d["X"], d["Y"], log_hyp=d["log_hyp"], n_centres=10,
                            H=10, constraints=[("x", -0.5, 0.3), TIP], risk=0.1)
    return obj, obj.rbf_params(d["centres"], d["targets"], d["log_lengthscales"])


@pytest.fixture(scope="module")
def synthetic():
    """A small objective on synthetic data (test_gradients.py's, where finite differences are
    clean) with bounds that some predicted steps keep and others break."""
    X, Y, hyp = cartpole_gp_data(np.random.default_rng(7), 30)
    return ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=6, H=8, alpha=0.05,
                             constraints=[("x", -1.5, 1.0), TIP], risk=0.1)


def huber(v) -> float:
    """sum h(v), h(v) = v^2 for v <= 1 and 2 v - 1 beyond (objective/constraints.py)."""
    v = np.asarray(v, float)
    return float(np.sum(np.where(v <= 1, v**2, 2 * v - 1)))


def test_declarations_resolve_by_name_index_and_weights():
    cs = CARTPOLE.constraint_set([("x", -0.2, 0.2), (3, -1, 7), TIP])
    assert cs.labels == ("x", "th", "tip") and cs.lo == (-0.2, -1.0, -0.6)
    np.testing.assert_array_equal(cs.A[:2], np.eye(6)[[0, 3]])
    y = CARTPOLE.augment(np.array([[0.3, 0, 0, np.pi / 2], [0.0, 0, 0, 0]]))
    np.testing.assert_allclose(cs.values(y), [[0.3, np.pi / 2, 0.8], [0, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(cs.violations(y), [[0.1, 0, 0.2], [0, 0, 0]], atol=1e-15)


@pytest.mark.parametrize("spec, match", [
    (("q", -1, 1), "unknown state 'q'; the states are x, xd, thd, th"),
    (("x", 0.2, -0.2), "lo must be below hi, got lo = 0.2, hi = -0.2"),
    (("x", 0.2, 0.2), "lo must be below hi"),
    (("x", -np.inf, 1), "must be finite"),
    ((7, -1, 1), "state index 7 out of range for 4 states"),
    (((1, 0, 0), -1, 1), "3 weights, expected 6"),
    (((0,) * 6, -1, 1), "not all zero"),
    (("x", "low", 1), "lo and hi must be numbers"),
    (("x", -1), r"must be \(state, lo, hi\)"),
])
def test_bad_declarations_are_named(spec, match):
    with pytest.raises(ValueError, match=match):
        resolve_constraints([spec], CARTPOLE.state_names, CARTPOLE.n_aug)


@pytest.mark.parametrize("risk", [0, 0.5, 0.7, -0.1, True, "0.1"])
def test_risk_outside_the_open_interval_is_refused(risk):
    with pytest.raises(ValueError, match=r"risk must be a number in \(0, 0.5\)"):
        risk_z(risk)


def test_z_is_the_two_sided_gaussian_quantile():
    assert risk_z(0.05) == pytest.approx(1.959964, abs=1e-6)
    assert 2 * norm.sf(risk_z(0.2)) == pytest.approx(0.2, rel=1e-12)


def test_margins_match_the_breakdown_and_the_numpy_reference(shared):
    """mu, sd of x from the breakdown's M_t, Sigma_t; of the tip from the numpy reference's
    exact sin/cos moments of N(M_t, Sigma_t); the margin from the two bounds, smoothed by at
    most SMOOTH w below the exact min(hi - mu - z sd, mu - z sd - lo), never above it."""
    obj, th = shared
    b = obj.breakdown(th)
    z = risk_z(0.1)
    cs = obj.constraints
    for t in range(obj.H):
        my, Sy = augment_moments(b["M"][t], b["Sigma"][t], CARTPOLE)
        for j in range(2):
            a = cs.A[j]
            assert b["con_mu"][j, t] == pytest.approx(a @ my, rel=1e-10, abs=1e-12)
            assert b["con_sd"][j, t] == pytest.approx(np.sqrt(a @ Sy @ a), rel=1e-8)
    mu, sd = b["con_mu"], b["con_sd"]
    lo, hi = np.array(cs.lo)[:, None], np.array(cs.hi)[:, None]
    exact = np.minimum(hi - mu - z * sd, mu - z * sd - lo)
    w = (hi - lo) / 2
    assert np.all(b["margin"] <= exact + 1e-12)
    assert np.all(b["margin"] >= exact - SMOOTH * w - 1e-12)
    g = obj.constraint_values(th)["g"]
    np.testing.assert_allclose(g, (b["margin"] / w).ravel(), rtol=1e-12)  # row j*H + t-1
    assert b["penalty"] == pytest.approx(huber(np.maximum(-g, 0)), rel=1e-12)


@pytest.mark.parametrize("shift", [0.0, 0.3])
def test_the_constraint_jacobian_and_the_penalty_gradient_match_finite_differences(synthetic,
                                                                                  shift):
    """dg/dtheta (every row) and d(J + rho P)/dtheta against central differences, at the
    start policy and at a moved one, both with margins of both signs."""
    obj = synthetic
    th0 = obj.initial_params()
    th = th0 + shift * np.random.default_rng(1).standard_normal(th0.size)
    J, dJ, g, jac = obj.constraint_derivs(th)
    assert jac.shape == (2 * obj.H, obj.n_params) and obj.n_constraint_rows == 2 * obj.H
    assert np.any(g < 0) and np.any(g > 0)  # both sides of the penalty's kink are tested
    assert shift == 0 or np.any(g < -1)  # and its linear part (violations > 1 half-width)
    fd = np.array([central_fd(lambda t, i=i: obj.constraint_values(t)["g"][i], th)
                   for i in range(len(g))])
    assert rel_err(jac, fd) < 1e-6
    assert rel_err(dJ, central_fd(lambda t: obj.constraint_values(t)["J"], th)) < 1e-6
    pen = obj.with_penalty(30.0)
    F, dF = pen.value_and_grad(th)
    assert F == pytest.approx(J + 30.0 * huber(np.maximum(-g, 0)), rel=1e-12)
    assert rel_err(dF, central_fd(lambda t: pen.value_and_grad(t)[0], th)) < 1e-6
    F, dF, P = obj.merit(th, 7.0, 0.05)  # the restoration start's merit J + rho P_shift
    assert P == pytest.approx(huber(np.maximum(0.05 - g, 0)), rel=1e-12)
    assert F == pytest.approx(J + 7.0 * P, rel=1e-12)
    assert rel_err(dF, central_fd(lambda t: obj.merit(t, 7.0, 0.05)[0], th)) < 1e-6


def test_the_penalty_weight_leaves_j_alone_unless_asked(shared):
    obj, th = shared
    assert obj.penalty == 0 and not obj.penalised
    J, _ = obj.value_and_grad(th)
    assert J == pytest.approx(obj.breakdown(th)["J"], rel=1e-12)
    assert obj.with_penalty(10.0).value(th) > J  # the start violates: P > 0
    with pytest.raises(ValueError, match="penalty weight must be >= 0"):
        obj.with_penalty(-1.0)


def test_an_unconstrained_objective_has_no_constraint_functions():
    d = np.load(DATA)
    obj = ae.make_objective(CARTPOLE, d["X"], d["Y"], log_hyp=d["log_hyp"], n_centres=10, H=3)
    assert obj.functions.constraints is None and "margin" not in obj.breakdown(
        obj.initial_params())
    with pytest.raises(ValueError, match="this objective has no constraints"):
        obj.constraint_values(obj.initial_params())


def test_the_smooth_form_is_a_conservative_soft_minimum_with_its_jacobian(synthetic):
    """'smooth': one row per constraint, s_j = -TAU ln sum_t exp(-g_jt / TAU), between
    min_t g_jt - TAU ln H and min_t g_jt; its Jacobian against central differences."""
    obj = dataclasses.replace(synthetic, constraint_form="smooth")
    assert obj.n_constraint_rows == 2
    th = obj.initial_params()
    cv = obj.constraint_values(th)
    G = cv["g"].reshape(2, obj.H)
    np.testing.assert_allclose(cv["rows"], -TAU * np.log(np.exp(-G / TAU).sum(axis=1)),
                               rtol=1e-12)
    assert np.all(cv["rows"] <= G.min(axis=1))
    assert np.all(cv["rows"] >= G.min(axis=1) - TAU * np.log(obj.H))
    J, dJ, r, jac = obj.constraint_derivs(th)
    np.testing.assert_array_equal(r, cv["rows"])
    fd = np.array([central_fd(lambda t, i=i: obj.constraint_values(t)["rows"][i], th)
                   for i in range(2)])
    assert rel_err(jac, fd) < 1e-6
