"""Synthetic cart-pole GP data for tests and benchmarks (not a model of the real plant)."""

from __future__ import annotations

import numpy as np


def cartpole_gp_data(rng: np.random.Generator, n: int, angle_range: float = 3.0):
    """Random GP data in the cart-pole layout and fixed, plausible hyperparameters.

    Returns X (n, 6) rows [x, xd, thd, sin th, cos th, u], Y (n, 4) small random differences,
    and hyp (8, 4): length-scales [1, 2, 2, 0.8, 0.8, 5], signal std e^-1, noise std e^-3.
    """
    th = rng.uniform(-angle_range, angle_range, n)
    X = np.column_stack([rng.standard_normal((n, 3)), np.sin(th), np.cos(th),
                         rng.uniform(-10, 10, n)])
    Y = 0.1 * rng.standard_normal((n, 4))
    hyp = np.vstack([np.log([1.0, 2.0, 2.0, 0.8, 0.8, 5.0])[:, None] * np.ones((1, 4)),
                     np.full((1, 4), -1.0), np.full((1, 4), -3.0)])
    return X, Y, hyp
