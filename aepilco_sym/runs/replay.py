"""Rebuild, from a run folder alone, the objective a learning run optimised in one trial.

Trial k planned on the rollouts of trials 0..k-1 with the GP hyperparameters (and FITC
inducing inputs) saved in trial k's record, starting from trial k-1's policy. So the GP is
rebuilt without training, and optimising from ``start`` repeats trial k's policy search
exactly (same numbers, same evaluations), which is how a line-search failure or a
non-finite probe in a long run can be examined afterwards. A constrained run's trial comes
back with its constraints, risk and penalty weight.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..gp.model import fitc_from_hyp, gp_from_hyp
from ..gp.settings import GPTrainSettings
from ..learning.config import LearnerConfig
from ..learning.loop import data_from_rollouts
from ..learning.optimizer import OptimResult, optimize_policy
from ..learning.records import TrialRecord
from ..objective.numeric import Objective, make_objective
from ..policy.make import make_policy
from ..problems.base import Problem
from .folder import load_trials, read_run


@dataclass
class TrialReplay:
    """Trial k of a saved run: its objective, its start and its recorded result."""

    config: LearnerConfig
    record: TrialRecord  # what the run saved for trial k
    objective: Objective  # J(theta) as trial k's policy search saw it
    start: np.ndarray  # the theta that search started from (n_params,)

    def search(self, **changes) -> OptimResult:
        """Repeat trial k's policy search (the run's optimizer, trial k's budget and the stall
        rule); keyword arguments of optimize_policy override them, e.g. method="lbfgsb".
        A trial whose search made no progress and was repeated from a fresh policy (its
        status says so) replays the first search only, and so does a trial whose Monte
        Carlo check searched again (LearnerConfig.mc_check; its status says so too)."""
        cfg = self.config
        kw = {"method": cfg.optimizer, "max_iter": cfg.search_budget(self.record.trial),
              "stall": cfg.stall(), "feasible_polish": cfg.feasible_polish}
        return optimize_policy(self.objective, self.start, **(kw | changes))


def trial_gp(problem: Problem, records, trial: int, config: LearnerConfig):
    """Trial ``trial``'s GP from a run's records (with their rollouts): its data are the
    rollouts of the trials before it, its hyperparameters (and FITC inducing inputs) the
    record's, so nothing is trained."""
    rec = records[trial]
    X, Y = data_from_rollouts(problem, [r for prev in records[:trial] for r in prev.rollouts])
    if rec.Xu is not None:
        return fitc_from_hyp(X, Y, rec.Xu, rec.hyp,
                             GPTrainSettings(max_iter=config.fitc_max_iter))
    return gp_from_hyp(X, Y, rec.hyp)


def replay_trial(out: Path, trial: int, problem: Problem | None = None) -> TrialReplay:
    """The objective of controlled trial ``trial`` (>= 1) of the run saved in ``out``.

    ``problem`` defaults to the system the folder names (loaded from its stored spec)."""
    out = Path(out)
    saved = read_run(out)
    cfg = saved.config
    p = saved.load_problem() if problem is None else problem
    recs = load_trials(out)
    done = [r.trial for r in recs]
    if isinstance(trial, bool) or not isinstance(trial, int) or trial not in done[1:]:
        raise ValueError(f"trial must be one of the finished controlled trials "
                         f"{done[1:]} of {out}, got {trial!r}")
    rec = recs[trial]
    gp = trial_gp(p, recs, trial, cfg)
    obj = make_objective(p, None, None, gp=gp, alpha=rec.alpha, seed=cfg.seed,
                         literal_sign=cfg.literal_sign, backend=cfg.backend,
                         policy=make_policy(p, cfg.policy, cfg.n_centres),
                         exploration=cfg.exploration, constraints=cfg.constraint_set(p),
                         risk=cfg.risk, constraint_form=cfg.constraint_form,
                         penalty=cfg.penalty_weight, noisy_input=cfg.noisy_input,
                         start_mixture=rec.start_mixture or 0.0)
    prev = recs[trial - 1].theta
    start = obj.initial_params() if prev is None else np.asarray(prev, float)
    return TrialReplay(cfg, rec, obj.with_reference(start), start)
