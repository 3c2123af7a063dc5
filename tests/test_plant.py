"""The true plant: integration accuracy, rollout shapes, observation noise, validation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from aepilco_sym import plant, problems

get_problem = problems.get_problem

NAMES = tuple(problems.PROBLEMS)


def zero_policy(p):
    return lambda x_obs, t: np.zeros(p.n_actions)


@pytest.mark.parametrize("name", NAMES)
def test_step_matches_an_independent_integrator(name):
    """One dt of CVODES against scipy's DOP853 at tight tolerances, with the action held."""
    p = get_problem(name)
    rng = np.random.default_rng(0)
    x = p.m0 + rng.standard_normal(p.n_state)
    u = rng.uniform(-1, 1, p.n_actions) * np.asarray(p.u_max)

    def rhs(t, s):
        return np.asarray(p.ode(s, u), float).ravel()

    ref = solve_ivp(rhs, (0.0, p.dt), x, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    np.testing.assert_allclose(plant.step(p, x, u), ref, rtol=1e-8, atol=1e-9)


def test_integrator_is_built_once_per_problem():
    p = get_problem("pendubot")
    assert plant.integrator(p) is plant.integrator(p)
    assert plant.integrator(p) is not plant.integrator(get_problem("double_pendulum"))


@pytest.mark.parametrize("name", NAMES)
def test_simulate_shapes_and_consistency(name):
    p = get_problem(name)
    rng = np.random.default_rng(1)
    seen = []

    def policy(x_obs, t):
        seen.append((t, x_obs.copy()))
        return 0.5 * np.asarray(p.u_max) * np.sin(t + np.arange(p.n_actions))

    T = 7
    ro = plant.simulate(p, p.m0, policy, T, rng)
    D0, U = p.n_state, p.n_actions
    assert ro.x_true.shape == (T + 1, D0) and ro.x_obs.shape == (T + 1, D0)
    assert ro.u.shape == (T, U) and ro.cost.shape == (T + 1,)
    np.testing.assert_array_equal(ro.x_true[0], p.m0)
    # the policy was called once per step, with the noisy observation and the step index
    assert [t for t, _ in seen] == list(range(T))
    np.testing.assert_array_equal(np.array([x for _, x in seen]), ro.x_obs[:T])
    assert not np.allclose(ro.x_obs, ro.x_true)
    # true states chain through step(), cost is the real cost on the true state
    for t in range(T):
        np.testing.assert_array_equal(ro.x_true[t + 1], plant.step(p, ro.x_true[t], ro.u[t]))
    np.testing.assert_array_equal(ro.cost, p.cost(ro.x_true))


def test_observation_noise_has_the_requested_std():
    p = get_problem("cartpole")
    ro = plant.simulate(p, p.m0, zero_policy(p), 300, np.random.default_rng(2))
    noise = ro.x_obs - ro.x_true  # 1204 draws
    assert abs(noise.mean()) < 0.0015
    assert 0.0088 < noise.std() < 0.0112
    ro0 = plant.simulate(p, p.m0, zero_policy(p), 5, np.random.default_rng(2), obs_noise_std=0.0)
    np.testing.assert_array_equal(ro0.x_obs, ro0.x_true)
    ro1 = plant.simulate(p, p.m0, zero_policy(p), 300, np.random.default_rng(2), obs_noise_std=0.1)
    assert 0.088 < (ro1.x_obs - ro1.x_true).std() < 0.112


@pytest.mark.parametrize("name", ("cartpole", "double_pendulum"))
def test_same_seed_same_rollout(name):
    p = get_problem(name)

    def run(seed):
        rng = np.random.default_rng(seed)
        return plant.simulate(p, p.m0, plant.random_policy(p, rng), 10, rng)

    a, b, c = run(5), run(5), run(6)
    for f in ("x_true", "x_obs", "u", "cost"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert not np.array_equal(a.u, c.u)


@pytest.mark.parametrize("name", NAMES)
def test_random_actions_are_uniform_within_u_max(name):
    p = get_problem(name)
    pol = plant.random_policy(p, np.random.default_rng(7))
    u = np.array([pol(np.zeros(p.n_state), t) for t in range(2000)])
    u_max = np.asarray(p.u_max)
    assert u.shape == (2000, p.n_actions)
    assert np.all(np.abs(u) <= u_max)
    assert np.all(u.max(axis=0) > 0.99 * u_max) and np.all(u.min(axis=0) < -0.99 * u_max)
    # uniform on [-a, a]: mean 0, std a / sqrt(3); fresh draws, so consecutive ones are unrelated
    np.testing.assert_allclose(u.mean(axis=0) / u_max, 0.0, atol=0.05)
    np.testing.assert_allclose(u.std(axis=0) / u_max, 1 / np.sqrt(3), rtol=0.05)
    assert len(np.unique(u[:, 0])) == 2000
    # in a rollout as well
    rng = np.random.default_rng(8)
    ro = plant.simulate(p, p.m0, plant.random_policy(p, rng), 20, rng)
    assert np.all(np.abs(ro.u) <= u_max)


def test_bad_inputs_raise_value_error():
    p = get_problem("cartpole")
    rng = np.random.default_rng(0)
    ok = zero_policy(p)
    with pytest.raises(ValueError, match="x0"):
        plant.simulate(p, np.zeros(3), ok, 5, rng)
    with pytest.raises(ValueError, match="x0"):
        plant.simulate(p, [0.0, np.nan, 0.0, 0.0], ok, 5, rng)
    with pytest.raises(ValueError, match="x0"):
        plant.simulate(p, "abcd", ok, 5, rng)
    for bad in (0, -1, 2.5, True, "3"):
        with pytest.raises(ValueError, match="n_steps"):
            plant.simulate(p, p.m0, ok, bad, rng)
    with pytest.raises(ValueError, match="rng"):
        plant.simulate(p, p.m0, ok, 5, 0)
    with pytest.raises(ValueError, match="policy_fn"):
        plant.simulate(p, p.m0, None, 5, rng)
    for bad in (-0.01, np.inf, "0.01"):
        with pytest.raises(ValueError, match="obs_noise_std"):
            plant.simulate(p, p.m0, ok, 5, rng, obs_noise_std=bad)
    with pytest.raises(ValueError, match="policy action at t = 0"):
        plant.simulate(p, p.m0, lambda x, t: np.zeros(2), 5, rng)
    with pytest.raises(ValueError, match="policy action at t = 2"):
        plant.simulate(p, p.m0, lambda x, t: np.array([np.nan if t == 2 else 0.0]), 5, rng)
    with pytest.raises(ValueError, match="u must have shape"):
        plant.step(p, p.m0, np.zeros((1, 1)))
    with pytest.raises(ValueError, match="x contains a non-finite"):
        plant.step(p, [np.inf, 0, 0, 0], [0.0])
    with pytest.raises(ValueError, match="problem"):
        plant.step("cartpole", p.m0, [0.0])
    with pytest.raises(ValueError, match="rng"):
        plant.random_policy(p, 42)


def test_a_problem_without_an_ode_is_refused_by_name():
    import dataclasses

    p = dataclasses.replace(get_problem("cartpole"), name="measured", ode=None)
    rng = np.random.default_rng(0)
    for call in (lambda: plant.simulate(p, p.m0, zero_policy(p), 5, rng),
                 lambda: plant.step(p, p.m0, [0.0]), lambda: plant.simulator(p)):
        with pytest.raises(ValueError, match="Problem 'measured' has no ODE.*--env"):
            call()


def test_the_simulator_draws_the_start_state_first():
    p = get_problem("cartpole")
    roll = plant.simulator(p)(zero_policy(p), 5, np.random.default_rng(4))
    rng = np.random.default_rng(4)
    ref = plant.simulate(p, rng.multivariate_normal(p.m0, p.S0), zero_policy(p), 5, rng)
    assert np.array_equal(roll.x_obs, ref.x_obs) and np.array_equal(roll.x_true, ref.x_true)
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator"):
        plant.simulator(p)(zero_policy(p), 5, 0)
