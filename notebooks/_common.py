"""Shared set-up of the notebooks: quick mode, the figure folder, a printed table."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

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
