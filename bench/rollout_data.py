"""Random-rollout training data for the benchmarks (as the learner's first trial), and the
held-out score of a GP fitted to it."""

from __future__ import annotations

import numpy as np

from aepilco_sym.gp.predict import predict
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


def held_out_log_density(gp, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Mean log N(y | mu, var_latent + sn^2) of held-out X (n, D), Y (n, E) under ``gp``,
    per output (E,); higher is better."""
    mu, var = predict(gp.X, gp.beta, gp.iK, gp.hyp, X)
    var = var + np.exp(2 * gp.hyp[-1])
    return np.mean(-0.5 * (np.log(2 * np.pi * var) + (Y - mu) ** 2 / var), axis=0)
