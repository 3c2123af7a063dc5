"""Chance constraints on the start mixture: every component keeps its own bounds (stacked
rows, exact derivatives), the worst component's margin and the band holding every
component's (IPOPT on it: tests/learning/test_constrained.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import norm

import aepilco_sym as ae
from aepilco_sym.objective.constraints import risk_z
from aepilco_sym.objective.start_mixture import start_components
from aepilco_sym.problems import CARTPOLE

from conftest import rel_err
from reference.synthetic import cartpole_gp_data

TIP = ((1.0, 0.0, 0.0, 0.0, 0.5, 0.0), -0.6, 0.6, "tip")  # x + l sin th, l = 0.5
LAM = 0.5


@pytest.fixture(scope="module", params=["step", "smooth"])
def pair(request):
    """A small constrained objective (test_constraints.py's synthetic one: some steps keep
    the bounds, others break them), with and without the start mixture."""
    X, Y, hyp = cartpole_gp_data(np.random.default_rng(7), 30)
    one = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=6, H=8, alpha=0.05,
                            constraints=[("x", -1.5, 1.0), TIP], risk=0.1,
                            constraint_form=request.param)
    return one, replace(one, start_mixture=LAM)


def components(one):
    """The single-Gaussian objectives from each mixture component's N(m_k, S_k)."""
    means, covs = start_components(one.m0, one.S0, LAM)
    return [replace(one, m0=m, S0=S) for m, S in zip(means, covs, strict=True)]


def test_every_component_keeps_its_own_bounds(pair):
    one, mix = pair
    comps = components(one)
    th = one.initial_params() + 0.2 * np.random.default_rng(3).standard_normal(one.n_params)
    cv = mix.constraint_values(th)
    each = [c.constraint_values(th) for c in comps]
    K, rows = len(comps), one.n_constraint_rows
    assert K == 9 and mix.n_constraint_rows == K * rows
    # IPOPT's rows and the margins are the components' own, stacked in component order
    np.testing.assert_allclose(cv["g"], np.concatenate([e["g"] for e in each]), rtol=1e-12)
    np.testing.assert_allclose(cv["rows"], np.concatenate([e["rows"] for e in each]),
                               rtol=1e-12)
    assert cv["rows"].shape == (K * rows,)
    # the components do not agree, so the stacked rows say more than one Gaussian's
    gs = np.array([e["g"] for e in each])
    assert np.ptp(gs, axis=0).max() > 0.05
    # the recorded margin is the worst component's; J and P are the components' means
    np.testing.assert_allclose(cv["margin"], np.min([e["margin"] for e in each], 0),
                               rtol=1e-12)
    assert cv["J"] == pytest.approx(np.mean([e["J"] for e in each]), rel=1e-12)
    assert cv["P"] == pytest.approx(np.mean([e["P"] for e in each]), rel=1e-12)
    # mu +- z sd is the smallest interval holding every component's band
    z = risk_z(one.risk)
    lo = np.min([e["mu"] - z * e["sd"] for e in each], 0)
    hi = np.max([e["mu"] + z * e["sd"] for e in each], 0)
    np.testing.assert_allclose(cv["mu"] - z * cv["sd"], lo, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(cv["mu"] + z * cv["sd"], hi, rtol=1e-12, atol=1e-14)
    assert np.all(cv["sd"] >= np.max([e["sd"] for e in each], 0) * (1 - 1e-12))
    # and the breakdown records them
    b = mix.breakdown(th)
    np.testing.assert_allclose(b["margin"], cv["margin"], rtol=1e-12)
    np.testing.assert_allclose(b["con_sd"], cv["sd"], rtol=1e-12)


def test_the_mixture_s_derivatives_match_finite_differences(pair):
    _, mix = pair
    th = mix.initial_params() + 0.2 * np.random.default_rng(4).standard_normal(mix.n_params)
    J, dJ, r, jac = mix.constraint_derivs(th)
    assert jac.shape == (mix.n_constraint_rows, mix.n_params)
    np.testing.assert_allclose(r, mix.constraint_values(th)["rows"], rtol=1e-12)
    h = 1e-6
    fd_r, fd_J = np.zeros_like(jac), np.zeros_like(dJ)
    for i in range(mix.n_params):
        e = np.zeros(mix.n_params)
        e[i] = h
        up, dn = mix.constraint_values(th + e), mix.constraint_values(th - e)
        fd_r[:, i] = (up["rows"] - dn["rows"]) / (2 * h)
        fd_J[i] = (up["J"] - dn["J"]) / (2 * h)
    assert rel_err(jac, fd_r) < 1e-6 and rel_err(dJ, fd_J) < 1e-6
    F, dF, P = mix.merit(th, 7.0, 0.05)
    assert F == pytest.approx(J + 7.0 * P, rel=1e-12)
    fd_F = np.array([(mix.merit(th + h * e, 7.0, 0.05)[0]
                      - mix.merit(th - h * e, 7.0, 0.05)[0]) / (2 * h)
                     for e in np.eye(mix.n_params)])
    assert rel_err(dF, fd_F) < 1e-6


@pytest.fixture(scope="module")
def cdf_pair():
    """The synthetic objective in the 'cdf' form, one Gaussian and the mixture."""
    X, Y, hyp = cartpole_gp_data(np.random.default_rng(7), 30)
    one = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=6, H=8, alpha=0.05,
                            constraints=[("x", -1.5, 1.0), TIP], risk=0.1,
                            constraint_form="cdf")
    return one, replace(one, start_mixture=LAM)


def test_the_cdf_form_is_the_mixture_s_probability_outside(cdf_pair):
    one, mix = cdf_pair
    th = one.initial_params() + 0.2 * np.random.default_rng(3).standard_normal(one.n_params)
    c = one.constraints
    lo, hi = np.asarray(c.lo)[:, None], np.asarray(c.hi)[:, None]
    for obj, comps in ((one, [one]), (mix, components(one))):
        each = [replace(k, constraint_form="step").constraint_values(th) for k in comps]
        P = np.mean([norm.cdf(lo, e["mu"], e["sd"]) + norm.sf(hi, e["mu"], e["sd"])
                     for e in each], axis=0)
        cv = obj.constraint_values(th)
        np.testing.assert_allclose(cv["g"], (1 - P / one.risk).ravel(), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(cv["margin"], 1 - P / one.risk, rtol=1e-9, atol=1e-12)
        assert obj.n_constraint_rows == c.n and cv["rows"].shape == (c.n,)
        assert np.all(cv["rows"] <= cv["g"].reshape(c.n, -1).min(axis=1))  # conservative
        assert 0.05 < P.max() and P.min() < 0.05  # steps on both sides of eps = 0.1
    # and Monte Carlo of the mixture's own prediction at the step nearest eps
    j, t = np.unravel_index(np.argmin(np.abs(P - 0.1)), P.shape)
    rng = np.random.default_rng(0)
    k = rng.integers(0, len(each), 400_000)
    s = np.array([e["mu"][j, t] for e in each])[k] + np.array(
        [e["sd"][j, t] for e in each])[k] * rng.standard_normal(k.size)
    share = np.mean((s < lo[j, 0]) | (s > hi[j, 0]))
    assert abs(share - P[j, t]) < 4 * np.sqrt(P[j, t] * (1 - P[j, t]) / k.size)


@pytest.mark.parametrize("which", [0, 1])
def test_the_cdf_form_s_derivatives_match_finite_differences(cdf_pair, which):
    obj = cdf_pair[which]
    th = obj.initial_params() + 0.2 * np.random.default_rng(4).standard_normal(obj.n_params)
    J, dJ, r, jac = obj.constraint_derivs(th)
    assert jac.shape == (obj.constraints.n, obj.n_params)
    h, eye = 1e-6, np.eye(obj.n_params)
    vals = [(obj.constraint_values(th + h * e), obj.constraint_values(th - h * e)) for e in eye]
    assert rel_err(jac, np.array([(u["rows"] - d["rows"]) / (2 * h) for u, d in vals]).T) < 1e-6
    assert rel_err(dJ, np.array([(u["J"] - d["J"]) / (2 * h) for u, d in vals])) < 1e-6
    F, dF, P = obj.merit(th, 7.0, 0.05)
    v = np.maximum(0, 0.05 - obj.constraint_values(th)["g"])
    assert P == pytest.approx(np.sum(np.where(v <= 1, v**2, 2 * v - 1)), rel=1e-12)
    assert F == pytest.approx(J + 7.0 * P, rel=1e-12) and P > 1  # both parts of the Huber
    fd = [(obj.merit(th + h * e, 7.0, 0.05)[0] - obj.merit(th - h * e, 7.0, 0.05)[0]) / (2 * h)
          for e in eye]
    assert rel_err(dF, np.array(fd)) < 1e-6
