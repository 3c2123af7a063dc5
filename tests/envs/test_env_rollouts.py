"""Learning from a Gymnasium environment: aepilco's own env gives the built-in numbers
exactly; a foreign env (a double integrator defined here, with a Problem without ODE) is
seeded from the learner's generator and its episodes are what the loop records."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from aepilco_sym import plant
from aepilco_sym.envs import env_rollouts
from aepilco_sym.learning import LearnerConfig, learn
from aepilco_sym.problems import CARTPOLE, PENDUBOT, Problem

CART = "aepilco/CartPoleSwingUp-v0"
FAST = {"max_iter": 3, "n_centres": 5, "gp_max_iter": 20}
DT = 0.1
#: a double integrator (position x, velocity v, force u), to be brought to x = 0
LINEAR = Problem(name="linear", state_names=("x", "v"), angle_idx=(), action_names=("u",),
                 u_max=(1.0,), dt=DT, horizon=12, mu0=(1.0, 0.0), s0_std=(0.05, 0.05),
                 cost_C=((1.0, 0.0),), cost_target=(0.0, 0.0), cost_widths=(0.5,),
                 n_centres=5, n_inducing=300, ode=None)


class LinearEnv(gym.Env):
    """x' = x + dt v, v' = v + dt u from x0 ~ N((1, 0), 0.05^2 I), observed with noise std
    0.01; info["state"] only if ``with_state``. Remembers its reset seeds and actions."""

    def __init__(self, with_state: bool = True):
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.with_state, self.seeds, self.actions = with_state, [], []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.seeds.append(seed)
        self._x = np.array([1.0, 0.0]) + 0.05 * self.np_random.standard_normal(2)
        return self._observe()

    def step(self, action):
        self.actions.append(np.array(action))
        x, v = self._x
        self._x = np.array([x + DT * v, v + DT * float(action[0])])
        obs, info = self._observe()
        return obs, -info.get("cost", 0.0), False, False, info

    def _observe(self):
        obs = self._x + 0.01 * self.np_random.standard_normal(2)
        return obs, ({"state": self._x.copy(), "cost": 1.0} if self.with_state else {})


def _same(a: plant.Rollout, b: plant.Rollout) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f))
               for f in ("x_true", "x_obs", "u", "cost"))


def test_own_env_rollouts_equal_the_simulator():
    collect = env_rollouts(gym.make(CART))
    assert collect.problem is CARTPOLE
    rngs = [np.random.default_rng(5) for _ in range(2)]
    a = collect(plant.random_policy(CARTPOLE, rngs[0]), CARTPOLE.horizon, rngs[0])
    b = plant.simulator(CARTPOLE)(plant.random_policy(CARTPOLE, rngs[1]), CARTPOLE.horizon,
                                  rngs[1])
    assert _same(a, b) and a.u.shape == (40, 1)
    assert rngs[0].bit_generator.state == rngs[1].bit_generator.state


def test_learning_through_the_env_gives_the_built_in_records():
    cfg = LearnerConfig(trials=2, seed=3, **FAST)
    via_env = list(learn(CARTPOLE, cfg, collect=env_rollouts(gym.make(CART))))
    built_in = list(learn(CARTPOLE, cfg))
    assert [r.trial for r in via_env] == [0, 1, 2]
    for a, b in zip(via_env, built_in, strict=True):
        assert all(_same(x, y) for x, y in zip(a.rollouts, b.rollouts, strict=True))
        assert np.array_equal(a.real_cost, b.real_cost) and a.success == b.success
    for a, b in zip(via_env[1:], built_in[1:], strict=True):
        assert a.J == b.J and np.array_equal(a.theta, b.theta) and np.array_equal(a.hyp, b.hyp)
    assert not np.array_equal(via_env[1].theta, via_env[2].theta)  # the trials did search


@pytest.mark.parametrize("with_state", [True, False])
def test_a_foreign_env_episode(with_state):
    env = LinearEnv(with_state)
    collect = env_rollouts(env, LINEAR)
    rng = np.random.default_rng(11)
    roll = collect(lambda x, t: np.array([2.0 if t % 2 else -0.3]), 6, rng)
    expect_seed = int(np.random.default_rng(11).integers(2**31))
    assert env.seeds == [expect_seed]  # reset with a seed drawn from the learner's generator
    # the actions as the env was given them: clipped to its Box and cast to its float32
    assert [a.dtype for a in env.actions] == [np.float32] * 6
    np.testing.assert_array_equal(roll.u[:, 0], np.float32([-0.3, 1.0] * 3))
    xs = roll.x_true
    if with_state:  # the env's own true state; observations differ from it by the noise
        assert np.array_equal(xs[1:, 0], xs[:-1, 0] + DT * xs[:-1, 1])
        assert 0 < np.abs(roll.x_obs - xs).max() < 0.05
    else:  # the observation stands in for the state
        assert np.array_equal(roll.x_obs, xs)
    assert np.array_equal(roll.cost, LINEAR.cost(xs))  # the Problem's cost, not the reward


def test_the_loop_learns_from_a_foreign_env():
    env = LinearEnv()
    recs = list(learn(LINEAR, LearnerConfig(trials=1, seed=2, **FAST),
                      collect=env_rollouts(env, LINEAR)))
    assert [r.trial for r in recs] == [0, 1] and recs[1].n_train == LINEAR.horizon
    assert len(env.seeds) == 2 and len(set(env.seeds)) == 2
    acts = np.array(env.actions, float).reshape(2, LINEAR.horizon)
    for k, rec in enumerate(recs):
        np.testing.assert_array_equal(rec.rollouts[0].u[:, 0], acts[k])
        assert rec.rollouts[0].x_obs.shape == (LINEAR.horizon + 1, 2)
    assert np.all(np.abs(acts) <= 1.0) and recs[1].theta is not None


def test_bad_envs_and_problems_are_named():
    with pytest.raises(ValueError, match="is not one of aepilco's environments, so give"):
        env_rollouts(LinearEnv())
    with pytest.raises(ValueError, match=r"observes shape \(2,\), but the Problem 'cartpole' "
                       r"has 4 states"):
        env_rollouts(LinearEnv(), CARTPOLE)
    with pytest.raises(ValueError, match="is the system 'cartpole', not the Problem 'pendubot'"):
        env_rollouts(gym.make(CART), PENDUBOT)
    with pytest.raises(ValueError, match="env must be a gymnasium.Env"):
        env_rollouts("aepilco/CartPoleSwingUp-v0")
    short = env_rollouts(gym.wrappers.TimeLimit(LinearEnv(), max_episode_steps=5), LINEAR)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="ended the episode after 5 of the 8 steps"):
        short(lambda x, t: np.zeros(1), 8, rng)
    with pytest.raises(ValueError, match=r"policy action at t = 0 must have shape \(1,\)"):
        short(lambda x, t: np.zeros(2), 3, rng)
