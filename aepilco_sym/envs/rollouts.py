"""Rollouts from a Gymnasium environment: ``env_rollouts(env, problem)`` is a rollout source
``collect(policy_fn, n_steps, rng) -> Rollout`` (plant.Collect) for ``learning.learn``.

Shapes: D0 = problem.n_state, U = problem.n_actions, T = n_steps.

* Seeding. aepilco's own environment (a ProblemEnv, possibly wrapped) is given the learner's
  generator (``env.unwrapped.np_random = rng``) and reset without a seed, so it draws the
  start state and every observation noise from rng exactly as plant.simulator does: the same
  seed gives the same numbers on either path. Any other environment keeps its own generator
  and is reset with ``seed=int(rng.integers(2**31))``, drawn from the learner's generator.
* Recorded: x_obs = the observations (T+1, D0); x_true = info["state"] where the environment
  gives it, else the observation; u (T, U) = the policy's action clipped to the action space
  and cast to its dtype, which is what the environment is given; cost = problem.cost(x_true).
  So for another environment the user's Problem states the cost, on the observation (or on
  info["state"]); the environment's own reward is not used.
* An episode must last n_steps steps: one that ends sooner is a ValueError.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from ..plant import PolicyFn, Rollout
from ..problems.base import Problem
from ..util.validate import as_array, integer
from .registry import problem_of


class EnvRollouts:
    """Rollout source running one episode of ``env`` per call (see the module docstring)."""

    def __init__(self, env: gymnasium.Env, problem: Problem | None = None):
        if not isinstance(env, gymnasium.Env):
            raise ValueError(f"env must be a gymnasium.Env, got {type(env).__name__}")
        own = problem_of(env)
        if problem is None and own is None:
            raise ValueError(f"{_name(env)} is not one of aepilco's environments, so give the "
                             "Problem stating its sizes, u_max, dt, horizon, cost and start "
                             "distribution (ode=None)")
        if problem is not None and not isinstance(problem, Problem):
            raise ValueError(f"problem must be a Problem, got {type(problem).__name__}")
        if own is not None and problem is not None and problem != own:
            raise ValueError(f"{_name(env)} is the system {own.name!r}, not the Problem "
                             f"{problem.name!r} given with it")
        self.env, self.problem, self.own = env, problem or own, own is not None
        p = self.problem
        obs_shape = getattr(env.observation_space, "shape", None)
        if obs_shape != (p.n_state,):
            raise ValueError(f"{_name(env)} observes shape {obs_shape}, but the Problem "
                             f"{p.name!r} has {p.n_state} states {p.state_names}")
        space = env.action_space
        if not isinstance(space, spaces.Box) or space.shape != (p.n_actions,):
            raise ValueError(f"{_name(env)} has the action space {space}, but the Problem "
                             f"{p.name!r} needs a Box of shape ({p.n_actions},) for "
                             f"{p.action_names}")

    def __call__(self, policy_fn: PolicyFn, n_steps: int, rng: np.random.Generator) -> Rollout:
        """One episode of n_steps steps; policy_fn(x_obs (D0,), t) -> action (U,)."""
        if not callable(policy_fn):
            raise ValueError(f"policy_fn must be callable, got {type(policy_fn).__name__}")
        n_steps = integer(n_steps, "n_steps")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        env, p, space = self.env, self.problem, self.env.action_space
        if self.own:
            env.unwrapped.np_random = rng
            obs, info = env.reset()
        else:
            obs, info = env.reset(seed=int(rng.integers(2**31)))
        x_true = np.empty((n_steps + 1, p.n_state))
        x_obs = np.empty((n_steps + 1, p.n_state))
        u_all = np.empty((n_steps, p.n_actions))
        x_obs[0], x_true[0] = self._record(obs, info, 0)
        for t in range(n_steps):
            u = as_array(policy_fn(x_obs[t].copy(), t), f"policy action at t = {t}",
                         (p.n_actions,))
            u = np.asarray(np.clip(u, space.low, space.high), dtype=space.dtype)
            u_all[t] = u
            obs, _reward, terminated, truncated, info = env.step(u)
            x_obs[t + 1], x_true[t + 1] = self._record(obs, info, t + 1)
            if (terminated or truncated) and t + 1 < n_steps:
                raise ValueError(f"{_name(env)} ended the episode after {t + 1} of the "
                                 f"{n_steps} steps (terminated={terminated}, truncated="
                                 f"{truncated}); the learner needs whole episodes of the "
                                 f"horizon (register it with max_episode_steps >= {n_steps})")
        return Rollout(x_true=x_true, x_obs=x_obs, u=u_all, cost=p.cost(x_true))

    def _record(self, obs, info, t: int) -> tuple[np.ndarray, np.ndarray]:
        """(observation, true state), each (D0,), at time t."""
        D0 = self.problem.n_state
        x_obs = as_array(obs, f"{_name(self.env)}: observation at t = {t}", (D0,))
        if isinstance(info, dict) and "state" in info:
            return x_obs, as_array(info["state"], f"{_name(self.env)}: info['state'] at "
                                   f"t = {t}", (D0,))
        return x_obs, x_obs


def env_rollouts(env: gymnasium.Env, problem: Problem | None = None) -> EnvRollouts:
    """The rollout source of ``env`` for learn(problem, config, collect=...): aepilco's own
    environments state their Problem; any other needs ``problem`` (which may have ode=None)."""
    return EnvRollouts(env, problem)


def _name(env) -> str:
    spec = getattr(env, "spec", None)
    return f"environment {spec.id!r}" if spec is not None else f"environment {env}"
