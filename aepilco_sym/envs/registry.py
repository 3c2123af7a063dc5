"""The ids of the four built-in systems, their factories, and ``make_env``.

Each id's entry point is a factory of this module (a "module:function" string, so the specs
stay JSON-friendly) and its ``max_episode_steps`` is the system's horizon. ``register()`` is
called when aepilco_sym.envs is imported (README, "Gymnasium").
"""

from __future__ import annotations

import gymnasium

from ..problems import CART_DOUBLE_PENDULUM, CARTPOLE, DOUBLE_PENDULUM, PENDUBOT
from ..problems.base import Problem
from .problem_env import ProblemEnv


def cartpole(**kwargs) -> ProblemEnv:
    return ProblemEnv(CARTPOLE, **kwargs)


def pendubot(**kwargs) -> ProblemEnv:
    return ProblemEnv(PENDUBOT, **kwargs)


def double_pendulum(**kwargs) -> ProblemEnv:
    return ProblemEnv(DOUBLE_PENDULUM, **kwargs)


def cart_double_pendulum(**kwargs) -> ProblemEnv:
    return ProblemEnv(CART_DOUBLE_PENDULUM, **kwargs)


#: id -> (factory, its problem)
ENVS: dict[str, tuple] = {
    "aepilco/CartPoleSwingUp-v0": (cartpole, CARTPOLE),
    "aepilco/PendubotSwingUp-v0": (pendubot, PENDUBOT),
    "aepilco/DoublePendulumSwingUp-v0": (double_pendulum, DOUBLE_PENDULUM),
    "aepilco/CartDoublePendulumSwingUp-v0": (cart_double_pendulum, CART_DOUBLE_PENDULUM),
}


def register() -> None:
    """Register every id of ENVS with gymnasium (once: importing again changes nothing)."""
    for env_id, (factory, problem) in ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=f"{__name__}:{factory.__name__}",
                               max_episode_steps=problem.horizon)


def make_env(env_id: str, **kwargs) -> gymnasium.Env:
    """``gymnasium.make(env_id, **kwargs)``; an unknown id (or a module:id whose module does
    not import) is a ValueError naming it."""
    if not isinstance(env_id, str) or not env_id:
        raise ValueError(f"a Gymnasium environment id must be a non-empty string, got "
                         f"{env_id!r}")
    try:
        return gymnasium.make(env_id, **kwargs)
    except (gymnasium.error.Error, ImportError) as exc:
        raise ValueError(f"cannot make the Gymnasium environment {env_id!r}: {exc}") from None


def problem_of(env: gymnasium.Env) -> Problem | None:
    """The Problem of aepilco's own environment (a ProblemEnv, possibly wrapped); None for
    any other environment."""
    inner = getattr(env, "unwrapped", None)
    return inner.problem if isinstance(inner, ProblemEnv) else None
