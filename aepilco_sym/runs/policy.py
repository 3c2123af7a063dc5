"""The learned policy of a run folder: the system, the policy object and its parameters."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..learning.records import handover_trial
from ..policy.make import actions, make_policy
from ..problems.base import Problem
from .folder import load_trials, read_run


@dataclass(frozen=True)
class RunPolicy:
    """A policy a run learned: ``policy.evaluate`` with ``theta`` on ``problem``'s inputs."""

    problem: Problem
    policy: object  # RBFPolicy or LinearPolicy
    theta: np.ndarray  # (n_params,)
    trial: int  # the trial that ran it

    def __call__(self, x) -> np.ndarray:
        """Action (U,) at ODE state x (D0,), or actions (k, U) at states (k, D0)."""
        u = actions(self.problem, self.policy, self.theta, x)
        return u[0] if np.ndim(x) == 1 else u


def load_run_policy(run_dir, trial: int | None = None, problem: Problem | None = None
                    ) -> RunPolicy:
    """The policy ``run_dir`` hands over (learning.records.handover_trial: its latest trial
    that succeeded, else its last controlled trial), or that of ``trial``.

    ``problem`` defaults to the system the folder names. ValueError for a folder without a
    run or without a learned policy."""
    run_dir = Path(run_dir)
    saved = read_run(run_dir)
    prob = saved.load_problem() if problem is None else problem
    recs = [r for r in load_trials(run_dir) if r.theta is not None]
    have = [r.trial for r in recs]
    pick = handover_trial(recs) if trial is None else trial
    recs = [r for r in recs if r.trial == pick]
    if not recs:
        what = f"trial {trial}" if trial is not None else "a finished controlled trial"
        raise ValueError(f"{run_dir}: no policy for {what} (trials with a policy: "
                         f"{', '.join(map(str, have)) or 'none'})")
    rec = recs[-1]
    cfg = saved.config
    policy = make_policy(prob, cfg.policy, cfg.n_centres)
    if rec.theta.shape != (policy.n_params,):
        raise ValueError(f"{run_dir}: theta of trial {rec.trial} has shape {rec.theta.shape}, "
                         f"expected ({policy.n_params},) for {policy}")
    return RunPolicy(prob, policy, np.asarray(rec.theta, float), rec.trial)
