"""Shared set-up of the notebooks: quick mode, the figure folder, a printed table, and the
synthetic GP data and timer the test suite and the benchmarks use (tests/reference/,
bench/timing.py: support code that does not ship in the library)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

_ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(_ROOT / "tests"), str(_ROOT / "bench")]
from reference.synthetic import cartpole_gp_data  # noqa: E402,F401
from timing import best_time  # noqa: E402,F401

#: AEPILCO_NOTEBOOK_QUICK=1 runs every notebook at reduced sizes (the test suite does).
QUICK = os.environ.get("AEPILCO_NOTEBOOK_QUICK") == "1"


def figure_dir() -> Path:
    """$AEPILCO_FIGURES, else notebooks/figures (not committed)."""
    root = os.environ.get("AEPILCO_FIGURES") or Path(__file__).resolve().parent / "figures"
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def table(header, rows, fmt="{:>12}"):
    """Print rows (sequences of numbers/strings) under header as a fixed-width table."""
    def cell(v):
        return fmt.format(f"{v:.3e}" if isinstance(v, float) else str(v))
    print("".join(cell(h) for h in header))
    for r in rows:
        print("".join(cell(v) for v in r))
