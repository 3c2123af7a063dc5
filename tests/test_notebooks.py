"""Every notebook (jupytext percent-format script in notebooks/) runs top to bottom in quick
mode; its assertions are its live checks, so a failing check fails the test."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]_*.py"))


def run_notebook(path: Path, fig_dir: Path, timeout: float = 240) -> subprocess.CompletedProcess:
    env = dict(os.environ, AEPILCO_NOTEBOOK_QUICK="1", AEPILCO_FIGURES=str(fig_dir),
               MPLBACKEND="Agg", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    return subprocess.run([sys.executable, str(path)], cwd=path.parent, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_the_six_notebooks_are_there():
    names = [p.name for p in NOTEBOOKS]
    assert len(names) == 6, names
    for p in NOTEBOOKS:
        text = p.read_text()
        assert "format_name: percent" in text and "\n# %%" in text, p.name
        assert "assert " in text, f"{p.name} has no live checks"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path):
    proc = run_notebook(path, tmp_path)
    assert proc.returncode == 0, f"{path.name} failed:\n{proc.stdout[-3000:]}\n{proc.stderr}"
    assert f"notebook {int(path.name[:2])} done" in proc.stdout


def test_a_failing_check_fails_the_run(tmp_path):
    nb = tmp_path / "99_broken.py"
    nb.write_text("# %%\nx = 1\n# %%\nassert x == 2, 'live check failed'\n")
    proc = run_notebook(nb, tmp_path)
    assert proc.returncode != 0 and "live check failed" in proc.stderr
