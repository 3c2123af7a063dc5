"""A policy as tables (policy/table.py): the same actions as the policy it was made from, for
both kinds on systems with one and two angles; bad tables and bad states are named."""

from __future__ import annotations

import numpy as np
import pytest

from aepilco_sym.policy import LinearPolicy, PolicyTable, RBFPolicy, actions, input_map
from aepilco_sym.problems import CART_DOUBLE_PENDULUM, CARTPOLE, PENDUBOT


def random_theta(problem, policy, rng):
    """Parameters with actions spread over the squashing's range (not all near 0)."""
    if isinstance(policy, LinearPolicy):
        return rng.standard_normal(policy.n_params)
    theta = policy.initial_params(problem, rng)
    theta[policy.nc * policy.P:policy.nc * (policy.P + policy.U)] *= 10
    return theta


@pytest.mark.parametrize("problem", [CARTPOLE, PENDUBOT, CART_DOUBLE_PENDULUM],
                         ids=lambda p: p.name)
@pytest.mark.parametrize("kind", ["rbf", "linear"])
def test_table_gives_the_policys_actions(problem, kind):
    rng = np.random.default_rng(5)
    pol = RBFPolicy.for_problem(problem, 9) if kind == "rbf" else LinearPolicy.for_problem(problem)
    theta = random_theta(problem, pol, rng)
    table = PolicyTable.from_policy(problem, pol, theta)
    assert table.kind == kind and table.n_actions == problem.n_actions
    X = np.vstack([rng.normal(problem.m0, 0.3, size=(40, problem.n_state)),
                   rng.uniform(-10, 10, size=(40, problem.n_state))])
    ref = actions(problem, pol, theta, X)
    assert np.ptp(ref) > 0.5 * max(problem.u_max)  # not a constant policy
    u = table(X)
    assert u.shape == ref.shape
    assert np.max(np.abs(u - ref)) <= 1e-12 * max(problem.u_max)
    one = table(X[3])  # one state: (1, U)
    assert one.shape == (1, problem.n_actions)
    assert np.max(np.abs(one - ref[3])) <= 1e-12 * max(problem.u_max)
    # a slightly different policy is seen at this tolerance
    th2 = theta.copy()
    th2[-1] += 1e-6
    assert np.max(np.abs(actions(problem, pol, th2, X) - u)) > 1e-12 * max(problem.u_max)


def test_input_map_follows_policy_idx():
    # pendubot: states (thd1, thd2, th1, th2), angles 2 and 3
    assert input_map(PENDUBOT) == (("x", 0), ("x", 1), ("sin", 2), ("cos", 2), ("sin", 3),
                                   ("cos", 3))
    x = np.array([[0.1, -0.2, 0.7, 2.0]])
    table = PolicyTable.from_policy(PENDUBOT, LinearPolicy.for_problem(PENDUBOT),
                                    np.zeros(7))
    assert np.array_equal(table.policy_inputs(x),
                          PENDUBOT.augment(x)[:, list(PENDUBOT.policy_idx)])


def test_bad_tables_and_states_are_named():
    good = {"W": np.ones((1, 5)), "b": np.zeros(1)}
    inputs = input_map(CARTPOLE)
    with pytest.raises(ValueError, match=r"W must have shape \(1, 5\), got \(1, 4\)"):
        PolicyTable("linear", 4, inputs, (10.0,), {"W": np.ones((1, 4)), "b": np.zeros(1)})
    with pytest.raises(ValueError, match="holds the arrays"):
        PolicyTable("linear", 4, inputs, (10.0,), {"W": np.ones((1, 5))})
    with pytest.raises(ValueError, match="policy kind must be 'rbf' or 'linear', got 'gp'"):
        PolicyTable("gp", 4, inputs, (10.0,), good)
    with pytest.raises(ValueError, match=r"\('tan', 3\)"):
        PolicyTable("linear", 4, (*inputs[:4], ("tan", 3)), (10.0,), good)
    with pytest.raises(ValueError, match=r"\('x', 4\)"):
        PolicyTable("linear", 4, (*inputs[:4], ("x", 4)), (10.0,), good)
    with pytest.raises(ValueError, match="u_max must be > 0"):
        PolicyTable("linear", 4, inputs, (0.0,), good)
    with pytest.raises(ValueError, match="non-finite"):
        PolicyTable("linear", 4, inputs, (10.0,), good | {"b": np.array([np.nan])})
    table = PolicyTable("linear", 4, inputs, (10.0,), good)
    with pytest.raises(ValueError, match=r"x must have shape \(4,\), got \(3,\)"):
        table(np.zeros(3))
    with pytest.raises(ValueError, match=r"x must have shape \(k, 4\), got \(2, 5\)"):
        table(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="non-finite"):
        table([0.0, np.inf, 0.0, 0.0])
