"""``--env ID``: the Gymnasium environment a run learns through. aepilco_sym.envs, and with
it gymnasium (an optional dependency), is imported here only when an id is given, so a run
without --env never imports gymnasium."""

from __future__ import annotations

from ..plant import Collect
from ..problems.base import Problem


def env_source(env_id: str, problem: Problem | None = None) -> tuple[Problem, Collect]:
    """The Problem and the rollout source of a run through ``env_id``. One of aepilco's ids
    states its own Problem (``problem``, if given, must be that one); any other id needs
    ``problem``. ValueError with the reason: gymnasium missing, unknown id, sizes differ."""
    try:
        from ..envs import ENVS, env_rollouts, make_env, problem_of
    except ModuleNotFoundError as exc:
        if exc.name != "gymnasium":
            raise
        raise ValueError(f"--env {env_id} needs gymnasium, which is not installed; install "
                         "it with: pip install 'aepilco-sym[gym]' (or pip install "
                         "'gymnasium>=1.0')") from None
    env = make_env(env_id)
    if problem is None and problem_of(env) is None:
        raise ValueError(f"--env {env_id} is not one of aepilco's environments "
                         f"({', '.join(ENVS)}), so give SYSTEM too: your Problem "
                         "(FILE.py:NAME, ode=None) stating its sizes, u_max, dt, horizon, "
                         "cost and start distribution (README, 'Gymnasium')")
    collect = env_rollouts(env, problem)
    return collect.problem, collect
