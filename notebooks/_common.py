"""Shared set-up of the notebooks: quick mode, the figure folder and showing a figure, a
printed table, and the synthetic GP data and timer the test suite and the benchmarks use
(tests/reference/, bench/timing.py: support code that does not ship in the library).

Figures are drawn with the Agg backend (as the library's own run figures are) and saved;
run as a notebook (the docs build executes them in a Jupyter kernel), ``show`` also displays
the saved PNG as the cell's output, so the page shows the very file the script writes."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "bench")]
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


def in_notebook() -> bool:
    """True inside an IPython kernel or shell (IPython imported and running)."""
    ipython = sys.modules.get("IPython")
    return ipython is not None and ipython.get_ipython() is not None


def show_png(path: Path) -> Path:
    """Display the PNG at path as the cell's output when run as a notebook; return path."""
    if in_notebook():
        from IPython.display import Image, display
        display(Image(filename=str(path)))
    return path


def show(fig, name: str, dpi: int = 100) -> Path:
    """Save fig as figure_dir()/name, close it, and show it (``show_png``); return the path."""
    import matplotlib.pyplot as plt

    path = figure_dir() / name
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return show_png(path)


def table(header, rows, fmt="{:>12}"):
    """Print rows (sequences of numbers/strings) under header as a fixed-width table."""
    def cell(v):
        return fmt.format(f"{v:.3e}" if isinstance(v, float) else str(v))
    print("".join(cell(h) for h in header))
    for r in rows:
        print("".join(cell(v) for v in r))
