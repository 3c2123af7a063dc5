"""``ProblemEnv``: any ``Problem`` with an ODE as a Gymnasium environment on the true plant.

Shapes: D0 = problem.n_state, U = problem.n_actions.

* ``reset()`` -> (obs (D0,), info): x0 ~ N(mu0, diag(s0_std^2)), obs = x0 + N(0, s^2 I).
* ``step(u)`` -> (obs, reward, terminated, truncated, info): u (U,) clipped to
  [-u_max, u_max], held for dt on the CVODES plant (plant.step, the learner's integrator);
  reward = -problem.cost(next true state); never terminated; truncated after ``horizon``
  steps. info = {"state": true state (D0,), "cost": its cost}.

Random numbers come from ``self.np_random`` in the order plant.simulate draws them from its
rng (x0 first, then each observation's noise before the policy acts), so an env given the
learner's generator (``env.unwrapped.np_random = rng``, then ``reset()`` without a seed)
produces the built-in rollout exactly.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from ..plant import integrator, step
from ..problems.base import Problem
from ..util.validate import as_array, finite_scalar
from .render import MechanismCanvas


class ProblemEnv(gymnasium.Env):
    """The true plant of ``problem`` (which needs an ODE) with observation noise std
    ``obs_noise_std`` (0.01, as plant.simulate); ``render_mode="rgb_array"`` draws
    ``problem.draw`` into (160, 320, 3) uint8 frames."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, problem: Problem, render_mode: str | None = None,
                 obs_noise_std: float = 0.01):
        if not isinstance(problem, Problem):
            raise ValueError(f"problem must be a Problem, got {type(problem).__name__}")
        integrator(problem)  # a problem without an ODE is refused here
        self.problem = problem
        self.obs_noise_std = finite_scalar(obs_noise_std, "obs_noise_std")
        if self.obs_noise_std < 0:
            raise ValueError(f"obs_noise_std must be >= 0, got {obs_noise_std!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.metadata = {"render_modes": ["rgb_array"],
                         "render_fps": max(1, round(1 / problem.dt))}
        self._canvas = MechanismCanvas(problem) if render_mode == "rgb_array" else None
        u_max = np.asarray(problem.u_max, float)
        self.action_space = spaces.Box(-u_max, u_max, dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(problem.n_state,),
                                            dtype=np.float64)
        self._x = None  # the true state (D0,); None before the first reset
        self._t = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; options {"state": x0 (D0,)} starts from x0 instead of a draw."""
        super().reset(seed=seed)
        options = {} if options is None else options
        unknown = set(options) - {"state"}
        if unknown:
            raise ValueError(f"reset options may hold only 'state', got {sorted(unknown)}")
        if "state" in options:
            x0 = as_array(options["state"], "reset option 'state'", (self.problem.n_state,))
        else:
            x0 = self.np_random.multivariate_normal(self.problem.m0, self.problem.S0)
        self._x, self._t = x0, 0
        return self._observe(), self._info()

    def step(self, action):
        if self._x is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        p = self.problem
        try:
            u = as_array(action, "action", (p.n_actions,))
        except ValueError as exc:  # name the value as well (a repr is too slow for every step)
            raise ValueError(f"{p.name}: {exc}; got the action {action!r}") from None
        u = np.clip(u, self.action_space.low, self.action_space.high)
        self._x = step(p, self._x, u)
        self._t += 1
        obs, info = self._observe(), self._info()
        return obs, -info["cost"], False, self._t >= p.horizon, info

    def render(self):
        if self._canvas is None:
            return None
        if self._x is None:
            raise gymnasium.error.ResetNeeded("call reset() before render()")
        return self._canvas.frame(self._x)

    def _observe(self) -> np.ndarray:
        # the noise is drawn here, once per observation, as plant.simulate does
        noise = self.np_random.standard_normal(self.problem.n_state)
        return self._x + self.obs_noise_std * noise

    def _info(self) -> dict:
        return {"state": self._x.copy(), "cost": float(self.problem.cost(self._x))}
