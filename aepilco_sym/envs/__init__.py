"""Gymnasium environments of the four built-in systems, and learning from any Gymnasium
environment (the only layer that imports gymnasium; ``import aepilco_sym`` does not).

* ``ProblemEnv(problem)``: a Problem with an ODE on the true plant (problem_env.py).
* Ids ``aepilco/CartPoleSwingUp-v0``, ``aepilco/PendubotSwingUp-v0``,
  ``aepilco/DoublePendulumSwingUp-v0``, ``aepilco/CartDoublePendulumSwingUp-v0``, each with
  ``max_episode_steps`` = the system's horizon (registry.py).
* ``env_rollouts(env, problem=None)``: the rollout source for ``learn(..., collect=...)``
  (rollouts.py).

Registration. Gymnasium 1.x has no plugin entry points (gym 0.2x and gymnasium 0.2x loaded the
``gymnasium.envs`` entry-point group at import; gymnasium 1.0 removed that), so the ids are
registered when this module is imported. Either let gymnasium import it::

    gymnasium.make("aepilco_sym.envs:aepilco/CartPoleSwingUp-v0")

or import it first::

    import aepilco_sym.envs
    gymnasium.register_envs(aepilco_sym.envs)  # a no-op that keeps linters from dropping it
    gymnasium.make("aepilco/CartPoleSwingUp-v0")
"""

from .problem_env import ProblemEnv
from .registry import ENVS, make_env, problem_of, register
from .rollouts import EnvRollouts, env_rollouts

register()

__all__ = ["ENVS", "EnvRollouts", "ProblemEnv", "env_rollouts", "make_env", "problem_of",
           "register"]
