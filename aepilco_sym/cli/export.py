"""``aepilco export RUN_DIR --to DIR [--trial K] [--force]``: a learned policy to ship."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..runs.export import export_policy
from ..runs.shipped import read_export
from .args import int_at_least


def add_parser(sub) -> argparse.ArgumentParser:
    ex = sub.add_parser("export", help="write a run's learned policy into a folder to ship",
                        description="Write policy.json + policy.npz (aepilco_sym.load_policy "
                        "reads them, with numpy alone), the policy as libm-only C with a test "
                        "program, and a README.txt, into a new folder.")
    ex.add_argument("run_dir", type=Path)
    ex.add_argument("--to", type=Path, required=True, metavar="DIR",
                    help="the folder to write (new or empty)")
    ex.add_argument("--trial", type=int_at_least("--trial"), default=None,
                    help="default: the run's latest trial that succeeded, else its last")
    ex.add_argument("--force", action="store_true",
                    help="replace DIR if it holds an earlier export")
    return ex


def cmd_export(a, ap) -> int:
    try:
        out = export_policy(a.run_dir, a.to, trial=a.trial, force=a.force)
    except ValueError as exc:  # PolicyFileError, RunFolderError
        ap.error(str(exc))
    sp = read_export(out)
    size = f"{sp.n_centres} centres" if sp.kind == "rbf" else "linear"
    print(f"{out}: the {sp.system} policy of trial {sp.trial} ({sp.kind}, {size}); "
          f"see {out / 'README.txt'}")
    return 0
