"""The shared cart-pole policy-search instance (../shared/bench) and its perturbed starts.

The instance fixes the GP (200 transitions, fixed hyperparameters) and a 10-centre start
policy; the original package reaches J = 9.23 from it in 150 line searches (25.67 with one
BLAS thread). Where a search leaves the cost plateau is sensitive to round-off, so searches
are compared from the shared start and from copies perturbed by 1e-6 (relative, seeded).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import aepilco_sym as ae
from aepilco_sym.problems import CARTPOLE

INSTANCE = Path(__file__).resolve().parents[2] / "shared" / "bench" / "cartpole-policy-search.npz"


def shared_objective(path: Path = INSTANCE):
    """(objective, start theta, the instance's arrays) of the instance file ``path``."""
    d = np.load(path)
    obj = ae.make_objective(CARTPOLE, d["X"], d["Y"], log_hyp=d["log_hyp"], n_centres=10)
    return obj, obj.rbf_params(d["centres"], d["targets"], d["log_lengthscales"]), d


def perturbed_starts(theta0: np.ndarray, n: int, seed: int = 0) -> list[np.ndarray]:
    """theta0 and n - 1 copies of it perturbed by 1e-6 relative (normal, seeded)."""
    rng = np.random.default_rng(seed)
    return [theta0] + [theta0 * (1 + 1e-6 * rng.standard_normal(theta0.shape))
                       for _ in range(n - 1)]
