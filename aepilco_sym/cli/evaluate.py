"""``aepilco eval RUN_DIR [--starts 100] [--trial K]``: how robust is a run's learned policy."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..runs.evaluate import evaluate_run
from ..runs.folder import RunFolderError
from .args import int_at_least


def add_parser(sub) -> argparse.ArgumentParser:
    ev = sub.add_parser("eval", help="run a learned policy from many start states")
    ev.add_argument("run_dir", type=Path)
    ev.add_argument("--starts", type=int_at_least("--starts"), default=100,
                    help="start states drawn from the system's start distribution")
    ev.add_argument("--trial", type=int_at_least("--trial"), default=None,
                    help="default: the last trial")
    ev.add_argument("--seed", type=int_at_least("--seed", 0), default=0)
    ev.add_argument("--no-plots", action="store_true", help="skip eval.png")
    return ev


def cmd_eval(a, ap) -> int:
    try:
        ev = evaluate_run(a.run_dir, n_starts=a.starts, trial=a.trial, seed=a.seed,
                          plot=not a.no_plots)
    except (ValueError, RunFolderError) as exc:
        ap.error(str(exc))
    print(f"{a.run_dir}: the policy of trial {ev.trial} succeeds from {int(ev.success.sum())} "
          f"of {ev.n_starts} start states ({100 * ev.success_rate:.0f}%); "
          f"{a.run_dir / 'eval.json'}" + ("" if a.no_plots else f", {a.run_dir / 'eval.png'}"))
    return 0
