"""``aepilco eval RUN_DIR [--starts 100] [--trial K]``: how robust is a run's learned policy."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..runs.evaluate import evaluate_run
from ..runs.folder import RunFolderError, read_run
from .args import int_at_least
from .env import env_source


def add_parser(sub) -> argparse.ArgumentParser:
    ev = sub.add_parser("eval", help="run a learned policy from many start states")
    ev.add_argument("run_dir", type=Path)
    ev.add_argument("--starts", type=int_at_least("--starts"), default=100,
                    help="start states drawn from the system's start distribution")
    ev.add_argument("--trial", type=int_at_least("--trial"), default=None,
                    help="default: the run's latest trial that succeeded, else its last")
    ev.add_argument("--seed", type=int_at_least("--seed", 0), default=0)
    ev.add_argument("--no-plots", action="store_true", help="skip eval.png")
    return ev


def cmd_eval(a, ap) -> int:
    try:
        saved = read_run(a.run_dir)
        problem, collect = None, None
        if saved.env is not None:  # the run learnt through an environment: evaluate on it
            problem, collect = env_source(saved.env, saved.load_problem())
        ev = evaluate_run(a.run_dir, n_starts=a.starts, trial=a.trial, seed=a.seed,
                          plot=not a.no_plots, problem=problem, collect=collect)
    except (ValueError, RunFolderError) as exc:
        ap.error(str(exc))
    print(f"{a.run_dir}: the policy of trial {ev.trial} succeeds from {int(ev.success.sum())} "
          f"of {ev.n_starts} start states ({100 * ev.success_rate:.0f}%)"
          + ("" if ev.outside is None else
             f" and leaves the constraints from {ev.n_outside} of them") + "; "
          f"{a.run_dir / 'eval.json'}" + ("" if a.no_plots else f", {a.run_dir / 'eval.png'}"))
    return 0
