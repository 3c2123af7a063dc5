"""The exploration terms (objective/terms.py): the expected posterior variance against Monte
Carlo, the information gain's formula, the normalised term's scale and reference, and every
mode's gradient against finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import aepilco_sym as ae
from aepilco_sym.blocks.gp_moments import gp_moments_expr
from aepilco_sym.objective.terms import EXPLORATION_MODES, info_gain_function
from aepilco_sym.problems import CARTPOLE

from conftest import central_fd, random_cov, random_gp, rel_err
from reference.synthetic import cartpole_gp_data


def _epistemic(g, backend):
    m, S = ca.MX.sym("m", g.D), ca.MX.sym("S", g.D, g.D)
    *_, V = gp_moments_expr(m, S, ca.DM(g.X), ca.DM(g.beta), ca.DM(g.hyp),
                            ca.DM(g.iK_stacked()), backend=backend, epistemic=True)
    return ca.Function("V", [m, S], [V])


@pytest.mark.parametrize("backend", ["graph", "compiled"])
def test_expected_posterior_variance_matches_monte_carlo(backend):
    rng = np.random.default_rng(5)
    g = random_gp(rng, N=20, D=3, E=2, sn=0.05)
    m, S = 0.4 * rng.standard_normal(3), random_cov(rng, 3, 0.5)
    V = np.array(_epistemic(g, backend)(m, S)).ravel()
    x = rng.multivariate_normal(m, S, 100_000)
    _, var = g.predict(x)  # latent posterior variance at each sample (n, E)
    se = var.std(0) / np.sqrt(len(x))
    assert np.all(np.abs(var.mean(0) - V) < 5 * se), (var.mean(0), V, se)
    # at a training input with S = 0 the model is nearly certain: V is about sn^2, not sf^2
    V0 = np.array(_epistemic(g, backend)(g.X[3], np.zeros((3, 3)))).ravel()
    assert np.all(V0 < 3 * np.exp(2 * g.hyp[-1])) and np.all(V0 >= 0)


def test_information_gain_formula_and_floor():
    f = info_gain_function(3)
    V, lsn = np.array([0.2, 0.0, 1e-3]), np.log([0.1, 0.2, 0.05])
    expect = 0.5 * np.sum(np.log(1 + V / np.exp(2 * lsn)))
    assert float(f(V, lsn)) == pytest.approx(expect, rel=1e-14)
    assert float(f([-1e-18, 0.0, 0.0], lsn)) == 0.0  # round-off below 0 is floored, no NaN


@pytest.fixture(scope="module")
def data():
    X, Y, hyp = cartpole_gp_data(np.random.default_rng(7), 30)
    return X, Y, hyp


def _obj(data, mode, alpha=0.3, **kw):
    X, Y, hyp = data
    return ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=6, H=8, alpha=alpha,
                             exploration=mode, **kw)


def test_modes_share_the_parts_and_weigh_them_as_documented(data):
    objs = {m: _obj(data, m) for m in EXPLORATION_MODES}
    th = objs["paper"].initial_params()
    parts = {m: o.breakdown(th) for m, o in objs.items()}
    ref = parts["paper"]
    for p in parts.values():  # same prediction, whatever the term
        assert np.array_equal(p["Ec"], ref["Ec"]) and np.array_equal(p["info"], ref["info"])
    H, D0 = 8, CARTPOLE.n_state
    assert parts["paper"]["explore"] == pytest.approx(-0.3 * ref["logdet"].sum(), rel=1e-12)
    assert parts["normalised"]["explore"] == pytest.approx(-0.3 * ref["logdet"].sum() / (H * D0),
                                                           rel=1e-12)
    assert parts["info-gain"]["explore"] == pytest.approx(-0.3 * ref["info"].sum(), rel=1e-12)
    assert np.all(ref["info"] > 0)
    assert ref["J"] == pytest.approx(ref["cost"] + ref["explore"], rel=1e-14)


def test_normalised_reference_and_weight(data):
    obj = _obj(data, "normalised")
    th = obj.initial_params()
    ref = obj.with_reference(th)
    assert ref.breakdown(th)["J"] == pytest.approx(obj.breakdown(th)["cost"], rel=1e-12)
    th2 = th + 0.05 * np.random.default_rng(0).standard_normal(th.shape)
    # the reference only shifts J: same gradient, same differences between policies
    assert np.array_equal(ref.value_and_grad(th2)[1], obj.value_and_grad(th2)[1])
    assert ref.value(th2) - ref.value(th) == pytest.approx(obj.value(th2) - obj.value(th),
                                                            rel=1e-10)
    doubled = ref.with_alpha(0.6)  # the term is linear in alpha: still 0 at the reference
    assert doubled.breakdown(th)["explore"] == pytest.approx(0.0, abs=1e-12)
    assert _obj(data, "paper").with_reference(th).J_offset == 0.0  # the paper's term stays


@pytest.mark.parametrize("mode", ["info-gain", "normalised"])
@pytest.mark.parametrize("backend", ["graph", "compiled"])
def test_new_modes_gradient_fd(data, mode, backend):
    obj = _obj(data, mode, alpha=2.0, backend=backend)
    th = obj.initial_params()
    _, g = obj.value_and_grad(th)
    fd = central_fd(lambda t: obj.value_and_grad(t)[0], th)
    assert rel_err(g, fd) < 1e-6


def test_bad_exploration_settings(data):
    with pytest.raises(ValueError, match="exploration must be one of"):
        _obj(data, "curiosity")
    with pytest.raises(ValueError, match="not of 'info-gain'"):
        _obj(data, "info-gain", literal_sign=True)
