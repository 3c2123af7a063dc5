"""The constrained policy search (learning/constrained.py): IPOPT (from the penalty search's
point) keeps every predicted bound where the unconstrained optimum breaks them, each IPOPT
request runs the graph once, the returned point is the best feasible iterate, and the
penalty search alone sits beside it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import norm

import aepilco_sym as ae
from aepilco_sym.learning import optimize_policy
from aepilco_sym.learning.constrained import (
    LBG,
    Evaluations,
    FeasibleBest,
    Stall,
    ipopt_constrained,
    penalty_start,
    polish,
)
from aepilco_sym.objective.constraints import risk_z
from aepilco_sym.objective.start_mixture import start_components
from aepilco_sym.problems import CARTPOLE

DATA = Path(__file__).parents[1] / "data" / "cartpole-policy-search.npz"
LIMIT, RISK, H = 0.45, 0.05, 15


def _band(obj, theta) -> float:
    """max_t |mu_t| + z sd_t of the cart position, straight from the breakdown's M, Sigma."""
    b = obj.breakdown(theta)
    return float(np.max(np.abs(b["M"][:, 0]) + risk_z(RISK) * np.sqrt(b["Sigma"][:, 0, 0])))


@pytest.fixture(scope="module")
def instance():
    """The shared cart-pole instance (real plant data) over H = 15 steps: the unconstrained
    optimum (40 BFGS line searches) and the same objective with |x| <= LIMIT."""
    d = np.load(DATA)
    kw = {"log_hyp": d["log_hyp"], "n_centres": 10, "H": H}
    base = ae.make_objective(CARTPOLE, d["X"], d["Y"], **kw)
    theta0 = base.rbf_params(d["centres"], d["targets"], d["log_lengthscales"])
    free = optimize_policy(base, theta0, method="bfgs-wp", max_iter=40)
    cons = ae.make_objective(CARTPOLE, d["X"], d["Y"], **kw, constraints=[("x", -LIMIT, LIMIT)],
                             risk=RISK)
    return base, cons, free


def test_ipopt_keeps_the_bounds_the_unconstrained_optimum_breaks(instance):
    base, cons, free = instance
    assert _band(base, free.theta) > LIMIT + 0.1  # the swing-up uses more track
    # 60: on an AMD EPYC the 40-iteration search (its penalty start is 40 line searches too)
    # ended 0.017 outside with no feasible iterate, while 30, 50, 60, 70, 80 and 100 all
    # ended feasible; 60 finds its feasible point by iteration 20 there
    res = optimize_policy(cons, free.theta, method="ipopt", max_iter=60)
    assert isinstance(res.restored, bool)  # whether the penalty search's point was outside
    assert res.feasible and res.min_margin >= 0
    assert _band(base, res.theta) <= LIMIT  # every step, from M and Sigma directly
    # still a swing-up attempt: lower J than doing nothing (J = H where the cost saturates)
    assert res.J == pytest.approx(cons.breakdown(res.theta)["J"], rel=1e-12)
    assert res.J < H - 1.0
    again = optimize_policy(cons, res.theta, method="ipopt", max_iter=5)  # a feasible start
    assert again.feasible and again.J <= res.J  # is never lost


def test_with_the_start_mixture_ipopt_keeps_every_component_s_bounds(instance):
    """Each of the 2 D0 + 1 components keeps |x| <= LIMIT at IPOPT's solution, checked on
    the single-Gaussian objective from each component's own N(m_k, S_k). The start (the
    shared policy with its targets scaled by 0.1) breaks them: its soft minimum is -4.4."""
    _, cons, _ = instance
    d = np.load(DATA)
    mix = replace(cons, start_mixture=0.5, constraint_form="smooth")
    start = cons.rbf_params(d["centres"], 0.1 * d["targets"], d["log_lengthscales"])
    assert mix.constraint_values(start)["rows"].min() < -1
    res = optimize_policy(mix, start, method="ipopt", max_iter=5)
    assert res.feasible and res.min_margin >= 0
    means, covs = start_components(cons.m0, cons.S0, 0.5)
    worst = [replace(cons, m0=m, S0=S).constraint_values(res.theta)["g"].min()
             for m, S in zip(means, covs, strict=True)]
    assert min(worst) == pytest.approx(res.min_margin, rel=1e-12)


def test_in_the_cdf_form_ipopt_keeps_the_mixture_s_probability_outside_below_the_risk(
        instance):
    """'cdf' with the mixture: at IPOPT's solution every step's predicted probability of
    leaving |x| <= LIMIT, the components' mean of their Gaussian tails (scipy), is <= RISK."""
    _, cons, _ = instance
    d = np.load(DATA)
    mix = replace(cons, start_mixture=0.5, constraint_form="cdf")
    start = cons.rbf_params(d["centres"], 0.1 * d["targets"], d["log_lengthscales"])
    res = optimize_policy(mix, start, method="ipopt", max_iter=5)
    assert res.feasible and res.min_margin >= 0
    means, covs = start_components(cons.m0, cons.S0, 0.5)
    each = [replace(cons, m0=m, S0=S).constraint_values(res.theta) for m, S in
            zip(means, covs, strict=True)]
    P = np.mean([norm.cdf(-LIMIT, e["mu"], e["sd"]) + norm.sf(LIMIT, e["mu"], e["sd"])
                 for e in each], axis=0)
    assert P.max() <= RISK and P.max() > 0.1 * RISK  # kept, and near the bound somewhere
    assert np.min([e["g"].min() for e in each]) < 0  # some component outside its own band


def test_a_penalty_point_outside_the_bounds_is_polished_inside_near_its_j(instance):
    """The polish carries the penalty search's point, a few per cent of the half-width
    outside, inside the bounds at about its J; IPOPT's own restoration from there (polish
    off) ends higher: on the benchmark's stuck trials it went to the hanging pole, J = H."""
    _, cons, free = instance
    ev = Evaluations(cons)
    x, _ = penalty_start(cons, free.theta, 10)
    J, g = ev.values(x)
    assert -0.2 < np.min(g) < 0  # just outside
    y, n = polish(cons, x, ev)
    Jy, gy = ev.values(y)
    assert n > 0 and np.min(gy) >= LBG
    assert Jy < J + 0.5 and Jy < H - 1.0
    assert polish(cons, y, ev)[1] == 0  # a point inside is left as it is
    on = ipopt_constrained(cons, free.theta, 10)
    off = ipopt_constrained(cons, free.theta, 10, feasible_polish=False)
    assert on.restored and off.restored  # both started from that point outside
    assert on.best.feasible and on.best.J <= Jy
    assert on.best.J < off.best.J


def test_the_penalty_search_beside_it_lowers_the_violation(instance):
    base, cons, free = instance
    res = optimize_policy(cons.with_penalty(1000.0), free.theta, method="bfgs-wp",
                          max_iter=40)
    b = cons.breakdown(res.theta)
    assert res.feasible is not None and res.min_margin == pytest.approx(
        np.min(b["margin"]) / LIMIT, rel=1e-9)
    assert _band(base, res.theta) < _band(base, free.theta) - 0.1
    assert b["penalty"] < cons.breakdown(free.theta)["penalty"] / 100


class _Counting:
    """An objective whose constraint passes are logged with the point they were made at."""

    def __init__(self, obj):
        self.obj, self.log = obj, []
        self.n_params, self.n_constraint_rows = obj.n_params, obj.n_constraint_rows
        self.penalty = obj.penalty

    def constraint_values(self, x):
        self.log.append(("value", np.asarray(x).tobytes()))
        return self.obj.constraint_values(x)

    def constraint_derivs(self, x):
        self.log.append(("deriv", np.asarray(x).tobytes()))
        return self.obj.constraint_derivs(x)

    def merit(self, x, rho, shift=0.0):
        return self.obj.merit(x, rho, shift)


def test_each_ipopt_request_evaluates_the_graph_once(instance):
    """IPOPT asks for f and g (and for grad f and dg) separately; the graph runs once for
    each point and kind, never twice."""
    _, cons, _ = instance
    counting = _Counting(cons)
    r = ipopt_constrained(counting, cons.initial_params(), 8)
    kinds = [k for k, _ in counting.log]
    assert len(counting.log) == len(set(counting.log))  # no point evaluated twice
    assert kinds.count("value") == r.n_value and kinds.count("deriv") == r.n_deriv
    assert r.n_deriv >= r.n_iter > 0


def test_evaluations_answer_values_from_a_derivative_pass():
    calls = []

    class Obj:
        def constraint_values(self, x):
            calls.append("v")
            return {"J": 1.0, "rows": np.ones(2)}

        def constraint_derivs(self, x):
            calls.append("d")
            return 1.0, np.zeros(3), np.ones(2), np.zeros((2, 3))

    ev = Evaluations(Obj())
    x = np.zeros(3)
    ev.values(x), ev.values(x), ev.derivs(x), ev.derivs(x), ev.values(x)
    ev.derivs(x + 1), ev.values(x + 1)
    assert calls == ["v", "d", "d"]


def test_the_best_point_is_the_lowest_feasible_one_else_the_least_violating():
    b = FeasibleBest()
    b.record(np.array([0.0]), 5.0, np.array([-0.3, 1.0]))
    b.record(np.array([1.0]), 3.0, np.array([-0.5]))  # lower J, more violation: not taken
    assert b.x[0] == 0.0 and not b.feasible
    b.record(np.array([2.0]), 9.0, np.array([0.0, 2.0]))  # feasible beats infeasible
    b.record(np.array([3.0]), 1.0, np.array([-1e-9]))  # infeasible never replaces it
    b.record(np.array([4.0]), 8.0, np.array([0.1]))
    b.record(np.array([5.0]), np.nan, np.array([0.5]))
    assert b.x[0] == 4.0 and b.J == 8.0 and b.feasible
    assert b.history == [5.0, 3.0, 9.0, 1.0, 8.0, np.inf]


def test_ipopt_stops_once_its_own_best_feasible_j_stalls():
    stall = Stall(window=3, tol=1e-4)
    # infeasible iterates never stop it, however long: a feasible start must not either
    assert not any(stall(5.0 - k, -0.1) for k in range(10))
    answers = [stall(J, 0.2) for J in (9.0, 8.0, 7.99999, 7.99998, 7.99997)]
    assert answers == [False, False, False, False, True]
    slow = Stall(window=3, tol=1e-8)
    assert not any(slow(J, 0.2) for J in (9.0, 8.0, 7.99999, 7.99998, 7.99997))
