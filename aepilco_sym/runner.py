"""Run a learner configuration into a run folder (resuming what is there): the one place that
ties the loop (learner.py) to the disk (runio.py) and the figures (plots.py). Used by the
``aepilco`` command and by paper_repro's runner (locally or on Dask workers)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from . import runio
from .learner import LearnerConfig, TrialRecord, learn
from .plots import animate_rollout, plot_cost, plot_learning_curve, plot_states
from .problems import get_problem


def run_to_folder(config: LearnerConfig, out: Path, *, plots: bool = True,
                  progress: Callable | None = None,
                  on_record: Callable[[TrialRecord], None] | None = None) -> list[TrialRecord]:
    """Continue (or start) the run of ``config`` in ``out``; every finished trial is saved
    before the next one starts. Returns all records. Raises runio.RunFolderError when ``out``
    holds another run or another process is running it."""
    out = Path(out)
    runio.check_run(out, config)  # refuse before creating anything
    out.mkdir(parents=True, exist_ok=True)
    with runio.run_lock(out):  # config and trials are written and read under the lock
        runio.open_run(out, config, load=False)
        return _continue(config, out, plots, progress, on_record)


def _continue(config, out, plots, progress, on_record) -> list[TrialRecord]:
    records = runio.load_trials(out)  # read under the lock: what is there now
    problem = get_problem(config.problem)
    for rec in learn(config, history=list(records), progress=progress):
        runio.save_trial(out, rec)
        records.append(rec)
        if on_record is not None:
            on_record(rec)
        if plots and rec.trial > 0:
            plot_cost(rec, problem, out / "cost_latest.png")
            plot_states(rec, problem, out / "states_latest.png")
            plot_learning_curve(records, problem, out / "learning_curve.png")
    if plots and len(records) > 1 and records[-1].trial > _gif_trial(out):
        animate_rollout(records[-1], problem, out / "rollout_latest.gif")
        (out / ".gif_trial").write_text(str(records[-1].trial))
    return records


def _gif_trial(out: Path) -> int:
    try:
        return int((out / ".gif_trial").read_text())
    except (OSError, ValueError):
        return -1


def run_task(config_dict: dict, out: str, plots: bool = False) -> dict:
    """Picklable task for process pools and Dask workers: run, then a small summary.
    BLAS is limited to one thread per task (tasks run side by side)."""
    from threadpoolctl import threadpool_limits

    from .learner import trials_to_success

    threadpool_limits(1)
    try:
        recs = run_to_folder(LearnerConfig(**config_dict), Path(out), plots=plots)
    except runio.RunBusyError:
        return {"out": str(out), "busy": True}  # another runner has it; rerun picks it up
    first, stayed = trials_to_success(recs)
    return {"out": str(out), "trials_done": recs[-1].trial, "trials_to_success": first,
            "stayed_solved": stayed, "busy": False}
