"""A policy for a problem by kind: the one place the learner, replay and export build one."""

from __future__ import annotations

import numpy as np

from .linear import LinearPolicy
from .rbf import RBFPolicy

#: Policy kinds the learner can run (LearnerConfig.policy, ``aepilco run --policy``).
POLICY_KINDS = ("rbf", "linear")


def make_policy(problem, kind: str = "rbf", n_centres: int | None = None):
    """``RBFPolicy.for_problem(problem, n_centres)`` or ``LinearPolicy.for_problem(problem)``."""
    if kind == "rbf":
        return RBFPolicy.for_problem(problem, n_centres)
    if kind == "linear":
        if n_centres is not None:
            raise ValueError("n_centres is a setting of the RBF policy, not of 'linear'")
        return LinearPolicy.for_problem(problem)
    raise ValueError(f"policy must be one of {POLICY_KINDS}, got {kind!r}")


def actions(problem, policy, theta, X) -> np.ndarray:
    """Deterministic actions (k, U) of ``policy`` with parameters theta at ODE states X
    (k, D0) or (D0,): augment, select the policy inputs, evaluate (numpy)."""
    Y = problem.augment(np.atleast_2d(np.asarray(X, float)))[:, list(problem.policy_idx)]
    return policy.evaluate(np.asarray(theta, float), Y)
