"""BFGS with a Wolfe-Powell line search (learning/bfgs.py): the line search's result satisfies
the conditions it claims, BFGS solves quadratics in n steps and Rosenbrock within a budget,
and the stall rule ends a creeping search (a cliff of non-finite values: test_objective.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from aepilco_sym.learning import optimize_policy
from aepilco_sym.learning.bfgs import (
    PRESETS,
    WolfeSettings,
    _cubic_min,
    bfgs_wolfe,
    line_search,
    zoom_line_search,
)
from aepilco_sym.util.tracker import BestTracker


def quadratic(n=6, seed=0, cond=1e3):
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = Q @ np.diag(np.geomspace(1, cond, n)) @ Q.T
    b = rng.standard_normal(n)
    x_star = np.linalg.solve(A, b)
    return (lambda x: (0.5 * x @ A @ x - b @ x, A @ x - b)), x_star


def rosenbrock(x):
    f = 100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2
    g = np.array([-400 * x[0] * (x[1] - x[0] ** 2) - 2 * (1 - x[0]), 200 * (x[1] - x[0] ** 2)])
    return f, g


def test_cubic_minimiser_is_exact_for_a_cubic():
    f = lambda z: (z - 0.3) ** 2 * (z + 2) + 1  # noqa: E731  local minimum at z = 0.3
    df = lambda z: 2 * (z - 0.3) * (z + 2) + (z - 0.3) ** 2  # noqa: E731
    assert _cubic_min(0.0, f(0.0), df(0.0), 1.0, f(1.0), df(1.0)) == pytest.approx(0.3)
    assert np.isnan(_cubic_min(1.0, 0.0, 0.0, 1.0, 0.0, 0.0))


@pytest.mark.parametrize("search", [line_search, zoom_line_search])
@pytest.mark.parametrize("z0", [1e-6, 0.1, 1.0, 50.0])
def test_line_search_meets_the_wolfe_powell_conditions(z0, search):
    fg, _ = quadratic()
    x = np.zeros(6)
    f0, g0 = fg(x)
    s = -g0
    cfg = WolfeSettings(rho=1e-4, sig=0.1)
    ok, z1, x1, f1, g1, n = search(fg, x, f0, g0, s, z0, cfg)
    assert ok and n <= cfg.max_evals
    z = (x1 - x) @ s / (s @ s)
    assert z1 == pytest.approx(z, rel=1e-12)
    assert f1 <= f0 + cfg.rho * z * (g0 @ s)
    assert abs(g1 @ s) <= cfg.sig * abs(g0 @ s)
    # a step of 1e-6 extrapolates by at most ext per evaluation: it needs several
    if z0 == 1e-6:
        assert n >= np.log(z / z0) / np.log(cfg.ext)


@pytest.mark.parametrize("preset", list(PRESETS))
def test_bfgs_solves_a_quadratic_in_about_n_line_searches(preset):
    fg, x_star = quadratic(n=6, cond=1e4)
    cfg = WolfeSettings(**{**PRESETS[preset].__dict__, "sig": 0.1})
    x, f, it, status = bfgs_wolfe(fg, np.zeros(6), 40, cfg)
    assert np.allclose(x, x_star, rtol=1e-6, atol=1e-8)
    assert it <= 15


@pytest.mark.parametrize("preset", list(PRESETS))
def test_bfgs_minimises_rosenbrock(preset):
    tr = BestTracker(rosenbrock)
    bfgs_wolfe(tr, np.array([-1.2, 1.0]), 100, PRESETS[preset])
    assert np.allclose(tr.best_x, [1.0, 1.0], atol=1e-5)
    assert tr.best_value == min(tr.history)


def test_the_stall_rule_ends_a_converged_search_early():
    from aepilco_sym.learning.optimizer import Stall

    rule = Stall(3, 1e-3)
    assert [rule(k, f) for k, f in enumerate([10.0, 9.0, 8.0, 7.999, 7.9985, 7.998])] == \
        [False, False, False, False, False, True]
    class Q:  # 1 + sum x^4: linear convergence, so J creeps towards 1 (a slow tail)
        def value_and_grad(self, x):
            return 1 + float(np.sum(x**4)), 4 * x**3

    full = optimize_policy(Q(), np.ones(6), method="bfgs-wp", max_iter=200)
    early = optimize_policy(Q(), np.ones(6), method="bfgs-wp", max_iter=200, stall=(5, 1e-6))
    orig = optimize_policy(Q(), np.ones(6), method="bfgs-wp-orig", max_iter=200, stall=(5, 1e-6))
    assert orig.status == "stalled" and orig.J == pytest.approx(full.J, rel=1e-6)
    assert early.status == "stalled" and early.n_iter < full.n_iter
    assert early.J == pytest.approx(full.J, rel=1e-6)
    with pytest.raises(ValueError, match="stall rule is a setting of the BFGS searches"):
        optimize_policy(Q(), np.ones(6), method="lbfgsb", stall=(5, 1e-6))


def test_the_search_retraces_the_original_package_on_the_shared_instance():
    """The original package's J after each line search on a fixed cart-pole policy search
    (tests/data/cartpole-policy-search.npz, from ../shared/bench; recorded under Octave). The
    same algorithm from the same start follows it until round-off takes the two apart (about
    the 13th line search); the Nocedal-Wright slope-ratio step rule leaves it by 4e-4 at the
    4th."""
    import aepilco_sym as ae
    from aepilco_sym.problems import CARTPOLE

    d = np.load(Path(__file__).parents[1] / "data" / "cartpole-policy-search.npz")
    obj = ae.make_objective(CARTPOLE, d["X"], d["Y"], log_hyp=d["log_hyp"], n_centres=10)
    theta0 = obj.rbf_params(d["centres"], d["targets"], d["log_lengthscales"])
    assert obj.value(theta0) == pytest.approx(float(d["J0"]), rel=1e-10)
    trace = []
    bfgs_wolfe(BestTracker(obj.value_and_grad), theta0, 10, PRESETS["bfgs-wp-orig"],
               stop=lambda it, f: trace.append(f) or False)
    zoom = []  # the default preset's line search and step rule part from it at once
    bfgs_wolfe(BestTracker(obj.value_and_grad), theta0, 4, PRESETS["bfgs-wp"],
               stop=lambda it, f: zoom.append(f) or False)
    assert np.max(np.abs(np.array(zoom) / d["reference_J_trace"][1:5] - 1)) > 1e-4
    assert len(trace) == 10  # every line search met the Wolfe-Powell conditions
    np.testing.assert_allclose(trace, d["reference_J_trace"][1:11], rtol=1e-5)


def test_two_failed_line_searches_restart_once_then_end():
    """With a gradient of the wrong sign no line search can succeed: the original's search
    ends after two, this one restarts once (H = I) and ends after the restart's two."""
    def wrong(x):
        return float(x @ x), -2 * x  # the true gradient is +2x

    x0 = np.ones(3)
    for restart, n_ls in ((False, 2), (True, 4)):
        tr = BestTracker(wrong)
        x, f, it, status = bfgs_wolfe(tr, x0, 50, WolfeSettings(restart=restart))
        assert (it, status) == (n_ls, "line search failed twice")
        assert np.array_equal(x, x0) and f == 3.0  # nothing lower was found
        assert len(tr.history) == 1 + 30 * n_ls  # each failure spent its 30 evaluations
