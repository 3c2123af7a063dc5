"""Rebuild, from a run folder alone, the objective a learning run optimised in one trial.

Trial k planned on the rollouts of trials 0..k-1 with the GP hyperparameters (and FITC
inducing inputs) saved in trial k's record, starting from trial k-1's policy. So the GP is
rebuilt without training, and optimising from ``start`` repeats trial k's policy search
exactly (same numbers, same evaluations), which is how a line-search failure or a
non-finite probe in a long run can be examined afterwards.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import gp_train
from .api import Objective, make_objective
from .gp import GaussianProcess, gp_from_hyp
from .learner import LearnerConfig, TrialRecord, data_from_rollouts
from .problems import get_problem
from .runio import CONFIG, RunFolderError, load_trials


@dataclass
class TrialReplay:
    """Trial k of a saved run: its objective, its start and its recorded result."""

    config: LearnerConfig
    record: TrialRecord  # what the run saved for trial k
    objective: Objective  # J(theta) as trial k's policy search saw it
    start: np.ndarray  # the theta that search started from (n_params,)


def replay_trial(out: Path, trial: int) -> TrialReplay:
    """The objective of controlled trial ``trial`` (>= 1) of the run saved in ``out``."""
    out = Path(out)
    try:
        cfg = LearnerConfig.from_dict(json.loads((out / CONFIG).read_text())["config"])
    except (OSError, ValueError, KeyError) as exc:
        raise RunFolderError(f"{out}: no readable aepilco run there ({exc})") from None
    recs = load_trials(out)
    done = [r.trial for r in recs]
    if isinstance(trial, bool) or not isinstance(trial, int) or trial not in done[1:]:
        raise ValueError(f"trial must be one of the finished controlled trials "
                         f"{done[1:]} of {out}, got {trial!r}")
    p = get_problem(cfg.problem)
    rec = recs[trial]
    X, Y = data_from_rollouts(p, [r for prev in recs[:trial] for r in prev.rollouts])
    if rec.Xu is not None:
        settings = gp_train.GPTrainSettings(max_iter=cfg.fitc_max_iter)
        beta, iK = gp_train.precompute_fitc(X, Y, rec.Xu, rec.hyp, settings)
        gp = GaussianProcess(rec.Xu, beta, iK, rec.hyp, sparse=True)
    else:
        gp = gp_from_hyp(X, Y, rec.hyp)
    obj = make_objective(p, None, None, gp=gp, alpha=rec.alpha, seed=cfg.seed,
                         n_centres=cfg.n_centres, literal_sign=cfg.literal_sign,
                         kernel=cfg.kernel)
    prev = recs[trial - 1].theta
    start = obj.initial_params() if prev is None else np.asarray(prev, float)
    return TrialReplay(cfg, rec, obj, start)
