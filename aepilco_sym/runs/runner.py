"""Run a learner configuration on a problem into a run folder (resuming what is there): the
one place that ties the loop (learning/) to the disk (folder.py) and the figures (plots.py).
Used by the ``aepilco`` command and by paper_repro's runner (locally or on Dask workers)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from ..learning.config import LearnerConfig
from ..learning.loop import learn
from ..learning.records import TrialRecord, handover_trial, trials_to_success
from ..objective.constraints import risk_z
from ..plant import Collect
from ..problems import load_problem
from ..problems.base import Problem
from . import folder
from .evaluate import EVAL, evaluate_run
from .plots import animate_rollout, plot_constraints, plot_cost, plot_learning_curve, plot_states


def run_to_folder(problem: Problem, config: LearnerConfig, out: Path, *, plots: bool = True,
                  progress: Callable | None = None,
                  on_record: Callable[[TrialRecord], None] | None = None,
                  eval_starts: int = 0, collect: Collect | None = None,
                  env_id: str | None = None) -> list[TrialRecord]:
    """Continue (or start) the run of ``config`` on ``problem`` in ``out``; every finished
    trial is saved before the next one starts. Once the run is finished, its final policy is
    evaluated from ``eval_starts`` start states (eval.json, eval.png; 0: not). Returns all
    records. Raises folder.RunFolderError when ``out`` holds another run, cannot be created,
    or another process is running it (RunBusyError).

    ``collect``: the rollout source of learning and evaluation (None: the built-in plant);
    with it, ``env_id`` is the Gymnasium id of its environment, which config.json records
    so that ``aepilco run --resume`` rebuilds it (envs.env_rollouts(make_env(env_id)))."""
    out = Path(out)
    if (collect is None) != (env_id is None):
        raise ValueError("run_to_folder takes collect and env_id together (the rollout "
                         f"source and the Gymnasium id config.json records), got "
                         f"collect={collect!r}, env_id={env_id!r}")
    if env_id is not None and (not isinstance(env_id, str) or not env_id):
        raise ValueError(f"env_id must be a Gymnasium id, got {env_id!r}")
    folder.check_run(out, problem, config, env_id)  # refuse before creating anything
    config.alpha_0(problem.default_alpha)  # an AEPILCO run without a weight: before, too
    config.constraint_set(problem)  # and an unknown constrained state
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise folder.RunFolderError(f"cannot create the run folder {out}: "
                                    f"{exc.strerror or exc}") from None
    try:
        with folder.run_lock(out):  # config and trials are written and read under the lock
            records = folder.open_run(out, problem, config, env_id)  # refuses before writing
            records = _continue(problem, config, out, records, plots, progress, on_record,
                                collect)
            if (eval_starts and config.finished(records)
                    and _eval_trial(out) != handover_trial(records)):
                evaluate_run(out, n_starts=eval_starts, problem=problem, plot=plots,
                             collect=collect)
            return records
    except BaseException:
        if created:
            folder.remove_if_unused(out)  # nothing finished: leave no folder behind
        raise


def _continue(problem, config, out, records, plots, progress, on_record, collect
              ) -> list[TrialRecord]:
    """Learn on after ``records`` (read from ``out`` under its lock), saving each trial."""
    cons = config.constraint_set(problem)
    for rec in learn(problem, config, history=list(records), progress=progress,
                     collect=collect):
        folder.save_trial(out, rec)
        records.append(rec)
        if on_record is not None:
            on_record(rec)
        if plots and rec.trial > 0:
            plot_cost(rec, problem, out / "cost_latest.png")
            plot_states(rec, problem, out / "states_latest.png")
            plot_learning_curve(records, problem, out / "learning_curve.png")
            if cons is not None:
                plot_constraints(rec, problem, cons, risk_z(config.risk),
                                 out / "constraints_latest.png")
    if (plots and problem.draw is not None and len(records) > 1
            and records[-1].trial > _gif_trial(out)):
        animate_rollout(records[-1], problem, out / "rollout_latest.gif")
        (out / ".gif_trial").write_text(str(records[-1].trial))
    return records


def _eval_trial(out: Path) -> int | None:
    try:
        return json.loads((out / EVAL).read_text())["trial"]
    except (OSError, ValueError, KeyError):
        return None


def _gif_trial(out: Path) -> int:
    try:
        return int((out / ".gif_trial").read_text())
    except (OSError, ValueError):
        return -1


def run_task(problem_spec: str, config_dict: dict, out: str, plots: bool = False,
             eval_starts: int = 100, threads: int = 1) -> dict:
    """Picklable task for process pools and Dask workers: load the system from its spec, run,
    then a small summary. BLAS runs on one thread and the compiled GP blocks on ``threads``
    (tasks run side by side; the blocks' numbers do not depend on their thread count)."""
    from threadpoolctl import threadpool_limits  # the worker's own setting, at task start

    from ..native import set_block_threads

    threadpool_limits(1)
    set_block_threads(threads)
    try:
        recs = run_to_folder(load_problem(problem_spec), LearnerConfig.from_dict(config_dict),
                             Path(out), plots=plots, eval_starts=eval_starts)
    except folder.RunBusyError:
        return {"out": str(out), "busy": True}  # another runner has it; rerun picks it up
    except folder.RunFolderError as err:  # e.g. a summary-only folder: the others go on
        return {"out": str(out), "busy": False, "error": str(err)}
    first, stayed = trials_to_success(recs)
    return {"out": str(out), "trials_done": recs[-1].trial, "trials_to_success": first,
            "stayed_solved": stayed, "busy": False}
