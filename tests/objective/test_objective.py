"""The objective: variants agree, the numpy reference agrees, sign flag, optimisers, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import aepilco_sym as ae
from aepilco_sym.learning import optimize_policy
from aepilco_sym.native import compiler
from aepilco_sym.problems import get_problem

from reference import numpy_ref
from reference.synthetic import cartpole_gp_data


def _data(rng, n=40):
    return (get_problem("cartpole"), *cartpole_gp_data(rng, n))


@pytest.fixture(scope="module")
def setup():
    rng = np.random.default_rng(3)
    p, X, Y, hyp = _data(rng)
    objs = {(k, h): ae.make_objective(p, X, Y, log_hyp=hyp, n_centres=8, H=10, alpha=0.1,
                                      backend=k, horizon_mode=h)
            for k in ("graph", "compiled") for h in ("inline", "call")
            if k == "graph" or compiler() is not None}
    return p, X, Y, hyp, objs


def test_variants_agree(setup):
    """Pure-graph reference vs compiled kernel, inlined vs call-node horizon.

    J agrees to 1e-10 relative; gradients to 1e-8: the policy's (K + 1e-4 I) solve has a
    condition number near 1e4, which lifts reassociation round-off (seen: 1.3e-10) above 1e-10.
    A wrong derivative shows up at O(1).
    """
    *_, objs = setup
    ref = objs[("graph", "inline")]
    th = ref.initial_params() + 0.05
    J0, g0 = ref.value_and_grad(th)
    for key, obj in objs.items():
        J, g = obj.value_and_grad(th)
        assert abs(J - J0) <= 1e-10 * abs(J0), key
        assert np.linalg.norm(g - g0) <= 1e-8 * np.linalg.norm(g0), key


def test_matches_numpy_reference(setup):
    p, X, Y, hyp, objs = setup
    obj = objs[("graph", "inline")]
    th = obj.initial_params()
    b = obj.breakdown(th)
    gp = {"X": obj.gp.X, "beta": obj.gp.beta, "iK": obj.gp.iK, "hyp": obj.gp.hyp}
    ref = numpy_ref.rollout_cost(th, p, gp, H=10, alpha=0.1, n_centres=8)
    assert np.allclose(b["Ec"], ref["cost_mean"], rtol=1e-9, atol=1e-12)
    assert np.allclose(b["M"], ref["M"], rtol=1e-8, atol=1e-10)
    assert np.allclose(b["Sigma"], ref["Sigma"], rtol=1e-8, atol=1e-14)
    assert np.allclose(b["logdet"], ref["logdet"], rtol=1e-8)  # ref floors with +1e-12 I
    assert abs(b["J"] - ref["J"]) < 1e-8 * abs(ref["J"])


def test_breakdown_consistent_and_sign_flag(setup):
    p, X, Y, hyp, objs = setup
    obj = objs[("graph", "inline")]
    th = obj.initial_params()
    b = obj.breakdown(th)
    assert b["Ec"].shape == (10,) and b["Sigma"].shape == (10, 4, 4) and b["M"].shape == (10, 4)
    assert np.isclose(b["J"], b["Ec"].sum() - 0.1 * b["logdet"].sum())
    assert np.all(b["Vc"] >= 0)
    lit = ae.make_objective(p, X, Y, log_hyp=hyp, n_centres=8, H=10, alpha=0.1,
                            literal_sign=True, backend="graph")
    assert np.isclose(lit.value(th), b["Ec"].sum() + 0.1 * b["logdet"].sum())
    assert np.isclose(b["logdet"][0], np.linalg.slogdet(b["Sigma"][0])[1])


@pytest.mark.parametrize("method", ["lbfgsb", "bfgs-wp", "ipopt"])
def test_optimisers_reduce_J_and_return_best(setup, method):
    *_, objs = setup
    obj = objs.get(("compiled", "inline"), objs[("graph", "inline")])  # the default path
    res = optimize_policy(obj, obj.initial_params(), method=method, max_iter=15)
    assert res.J <= res.J0
    assert res.J == min(res.history)
    assert np.isclose(obj.value(res.theta), res.J)
    assert isinstance(res.status, str) and res.status
    assert res.n_eval == len(res.history)


def test_public_api_shapes_and_rbf_params(setup):
    p, X, Y, hyp, objs = setup
    obj = objs[("graph", "inline")]
    assert obj.n_params == 8 * 5 + 8 + 5
    rng = np.random.default_rng(0)
    c, t, ls = rng.standard_normal((8, 5)), rng.standard_normal((8, 1)), np.zeros(5)
    th = obj.rbf_params(c, t, ls)
    assert th.shape == (obj.n_params,)
    assert np.array_equal(th[:40], c.ravel()) and np.array_equal(th[40:48], t.ravel())
    J, g = obj.value_and_grad(th)
    assert isinstance(J, float) and g.shape == (obj.n_params,)


def test_fit_gp_predict_and_moments():
    rng = np.random.default_rng(1)
    X = rng.uniform(-2, 2, (60, 2))
    Y = np.column_stack([np.sin(X[:, 0]), X[:, 1] ** 2 / 4]) + 0.01 * rng.standard_normal((60, 2))
    gp = ae.fit_gp(X, Y, seed=0)
    Xs = rng.uniform(-1.5, 1.5, (20, 2))
    mu, var = gp.predict(Xs)
    assert mu.shape == var.shape == (20, 2) and np.all(var > 0)
    assert np.abs(mu[:, 0] - np.sin(Xs[:, 0])).max() < 0.05
    M, S, io = gp.predict_moments(np.zeros(2), 0.01 * np.eye(2))
    assert M.shape == (2,) and S.shape == (2, 2) and io.shape == (2, 2)
    M0, S0, io0 = gp.predict_moments(np.zeros(2), np.zeros((2, 2)))
    mu0, var0 = gp.predict(np.zeros((1, 2)))
    assert np.allclose(M0, mu0.ravel()) and np.allclose(np.diag(S0), var0.ravel())
    assert np.allclose(io0, 0)


@pytest.mark.parametrize("kwargs, match", [
    ({"problem": "cartpole"}, "problem must be a Problem"),
    ({"X": np.zeros((0, 6))}, "X"),
    ({"X": np.zeros((5, 5))}, r"X must have shape \(n, 6\)"),
    ({"Y": np.full((40, 4), np.nan)}, "Y contains a non-finite value"),
    ({"alpha": float("inf")}, "alpha must be finite"),
    ({"n_centres": 0}, "n_centres"),
    ({"log_hyp": np.zeros((3, 4))}, r"log_hyp must have shape \(8, 4\)"),
])
def test_make_objective_bad_input(setup, kwargs, match):
    p, X, Y, hyp, _ = setup
    args = {"problem": p, "X": X, "Y": Y}
    args.update(kwargs)
    prob = args.pop("problem")
    Xa, Ya = args.pop("X"), args.pop("Y")
    if Xa.shape[0] != Ya.shape[0] and "Y" not in kwargs:
        Ya = np.zeros((Xa.shape[0], 4))
    args.setdefault("log_hyp", hyp)
    with pytest.raises(ValueError, match=match):
        ae.make_objective(prob, Xa, Ya, **args)


def test_bad_theta_and_moments_input(setup):
    *_, objs = setup
    obj = objs[("graph", "inline")]
    with pytest.raises(ValueError, match="theta must have shape"):
        obj.value_and_grad(np.zeros(3))
    with pytest.raises(ValueError, match="theta contains a non-finite"):
        obj.value_and_grad(np.full(obj.n_params, np.nan))
    S_bad = np.eye(6)
    S_bad[0, 1] = 1.0
    with pytest.raises(ValueError, match="not symmetric"):
        obj.gp.predict_moments(np.zeros(6), S_bad)
    with pytest.raises(ValueError, match="positive semi-definite"):
        obj.gp.predict_moments(np.zeros(6), -np.eye(6))


class _CliffObjective:
    """sum_i sqrt(1 + (x_i - 3)^2), NaN beyond x_i > 6: far from its minimum the gradient is
    nearly constant, so secant steps and extrapolations are long and probe the NaN region."""

    n_params = 2

    def value_and_grad(self, x):
        d = np.asarray(x) - 3.0
        if np.any(x > 6.0):
            return np.nan, np.full(2, np.nan)
        r = np.sqrt(1.0 + d * d)
        return float(r.sum()), d / r


@pytest.mark.parametrize("method", ["lbfgsb", "bfgs-wp", "bfgs-wp-orig"])
def test_a_non_finite_probe_makes_the_line_search_back_off_not_stop(method):
    res = optimize_policy(_CliffObjective(), np.full(2, -20.0), method=method, max_iter=100)
    assert res.n_failed >= 1  # the cliff was probed ...
    assert np.inf in res.history
    assert np.allclose(res.theta, 3.0, atol=1e-3)  # ... and the search went on to the minimum
    assert res.J == min(res.history)


def test_a_non_finite_start_is_a_clear_error():
    with pytest.raises(ValueError, match="not finite at the initial parameters"):
        optimize_policy(_CliffObjective(), np.full(2, 11.0))
