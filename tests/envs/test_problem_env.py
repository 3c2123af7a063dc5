"""ProblemEnv and the four registered ids: Gymnasium's checker, seeding, one step against the
plant, clipping, truncation, rendering, and bad input."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.utils.env_checker import check_env

import aepilco_sym.envs as envs
from aepilco_sym import plant
from aepilco_sym.envs import ENVS, ProblemEnv
from aepilco_sym.problems import CARTPOLE, PENDUBOT

CART = "aepilco/CartPoleSwingUp-v0"
#: check_env's advice that does not fit a physical plant: actions in newtons (not [-1, 1]) and
#: states without bounds (cart position, unwrapped angles)
ADVICE = ("For Box action spaces, we recommend using a symmetric and normalized space",
          "A Box observation space minimum value is -infinity",
          "A Box observation space maximum value is infinity")


@pytest.mark.parametrize("env_id", list(ENVS))
def test_gymnasium_env_checker_passes(env_id):
    env = gym.make(env_id)
    problem = ENVS[env_id][1]
    assert env.unwrapped.problem is problem and env.spec.max_episode_steps == problem.horizon
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)  # with the spec: it also makes the env with render_mode
    other = [str(w.message) for w in caught if not any(a in str(w.message) for a in ADVICE)]
    assert not other, other
    assert len(caught) == len(ADVICE)  # the advice was given, so the filter above is needed
    assert env.metadata["render_fps"] == round(1 / problem.dt)


def test_reset_draws_x0_then_the_observation_noise():
    env = gym.make(CART)
    obs, info = env.reset(seed=7)
    again, _ = env.reset(seed=7)
    other, _ = env.reset(seed=8)
    assert np.array_equal(obs, again) and not np.array_equal(obs, other)
    rng, _ = seeding.np_random(7)  # what reset(seed=7) seeds np_random with
    x0 = rng.multivariate_normal(CARTPOLE.m0, CARTPOLE.S0)
    assert np.array_equal(info["state"], x0)
    assert np.array_equal(obs, x0 + 0.01 * rng.standard_normal(4))
    assert obs.dtype == np.float64 and env.observation_space.contains(obs)


def test_a_step_is_the_plant_step_and_the_reward_its_cost():
    env = gym.make(CART)
    _, info = env.reset(seed=1)
    u = np.array([3.5])
    obs, reward, terminated, truncated, info1 = env.step(u)
    x1 = plant.step(CARTPOLE, info["state"], u)
    assert np.array_equal(info1["state"], x1)
    assert reward == -info1["cost"] == pytest.approx(-float(CARTPOLE.cost(x1)), rel=1e-15)
    assert not terminated and not truncated
    assert np.abs(obs - x1).max() < 0.1 and not np.array_equal(obs, x1)  # noise std 0.01


def test_the_action_is_clipped_to_u_max():
    env = gym.make(CART)
    states = []
    for u in (50.0, 10.0, -1e9, -10.0):
        env.reset(seed=2)
        states.append(env.step(np.array([u]))[4]["state"])
    assert np.array_equal(states[0], states[1]) and np.array_equal(states[2], states[3])
    assert not np.array_equal(states[0], states[2])


def test_truncated_at_the_horizon_never_terminated():
    for env in (gym.make(CART), ProblemEnv(CARTPOLE)):  # the time limit and the env's own
        env.reset(seed=0)
        flags = [env.step(np.zeros(1))[2:4] for _ in range(CARTPOLE.horizon)]
        assert flags[:-1] == [(False, False)] * (CARTPOLE.horizon - 1)
        assert flags[-1] == (False, True)


def test_render_draws_the_mechanism_and_follows_the_state():
    env = gym.make(CART, render_mode="rgb_array")
    env.reset(options={"state": [0.0, 0.0, 0.0, 0.0]})
    down = env.render()
    env.reset(options={"state": [0.0, 0.0, 0.0, np.pi]})
    up = env.render()
    assert down.shape == up.shape == (160, 320, 3) and down.dtype == np.uint8
    assert not np.array_equal(down, up)
    # the pole is drawn (dark pixels) below the ground line when hanging, above when upright
    dark = [np.argwhere(img.sum(axis=2) < 450)[:, 0] for img in (down, up)]
    assert dark[0].mean() > 80 > dark[1].mean()
    assert gym.make(CART).unwrapped.render() is None  # no render_mode: nothing drawn


def test_bad_input_is_a_clear_error():
    env = gym.make(CART)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"cartpole: action must have shape \(1,\), got \(2,\); "
                       r"got the action array\(\[1., 2.\]\)"):
        env.step(np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match=r"non-finite value at index \(0,\): nan; got the "
                       r"action array\(\[nan\]\)"):
        env.step(np.array([np.nan]))
    with pytest.raises(ValueError, match="must be a numeric array.*got the action 'push'"):
        env.step("push")
    with pytest.raises(ValueError, match="reset options may hold only 'state'"):
        env.reset(options={"x0": [0, 0, 0, 0]})
    with pytest.raises(gym.error.ResetNeeded):
        ProblemEnv(CARTPOLE).step(np.zeros(1))
    with pytest.raises(ValueError, match="render_mode must be None or 'rgb_array'"):
        ProblemEnv(CARTPOLE, render_mode="human")
    with pytest.raises(ValueError, match="obs_noise_std must be >= 0"):
        ProblemEnv(CARTPOLE, obs_noise_std=-1.0)
    with pytest.raises(ValueError, match="'pendubot' has no draw function"):
        ProblemEnv(dataclasses.replace(PENDUBOT, draw=None), render_mode="rgb_array")
    with pytest.raises(ValueError, match="'measured' has no ODE"):
        ProblemEnv(dataclasses.replace(CARTPOLE, name="measured", ode=None))
    with pytest.raises(ValueError, match="problem must be a Problem"):
        ProblemEnv("cartpole")


def test_the_ids_register_on_import_and_by_module_prefix():
    """gymnasium's module:id form imports aepilco_sym.envs itself (a fresh process)."""
    code = ("import gymnasium as gym\n"
            "env = gym.make('aepilco_sym.envs:aepilco/PendubotSwingUp-v0')\n"
            "print(env.unwrapped.problem.name, env.spec.max_episode_steps)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout.split()
    assert out == ["pendubot", str(PENDUBOT.horizon)]
    gym.register_envs(envs)
    assert set(ENVS) <= set(gym.registry)
    envs.register()  # again: no second registration (which would warn, an error here)
