"""Random-rollout training data for the benchmarks (as the learner's first trial)."""

from __future__ import annotations

import numpy as np

from aepilco_sym.learning.loop import data_from_rollouts
from aepilco_sym.plant import random_policy, simulate


def random_data(p, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """GP inputs X (n, D) and targets Y (n, E) of random rollouts of problem ``p`` (actions
    uniform in [-u_max, u_max], drawn every step) from its start distribution."""
    rolls, count = [], 0
    while count < n:
        rolls.append(simulate(p, rng.multivariate_normal(p.m0, p.S0), random_policy(p, rng),
                              p.horizon, rng))
        count += p.horizon
    X, Y = data_from_rollouts(p, rolls)
    return X[:n], Y[:n]
