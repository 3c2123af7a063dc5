"""``python -m paper_repro.report``: collect the rows, write CSV/JSON/PNG and REPRODUCTION.md."""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
from dataclasses import asdict
from pathlib import Path

from ..configs import VARIANTS
from ..run import DEFAULT_OUT
from .figures import figures
from .markdown import HEADER, markdown
from .rows import RunRow, collect
from .stats import tables
from .variants import compare_all

RESULTS = Path(__file__).parent.parent / "results"
MARKDOWN = Path(__file__).parent.parent.parent / "REPRODUCTION.md"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m paper_repro.report")
    ap.add_argument("--runs", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--variant", nargs="+", default=list(VARIANTS),
                    help=f"one or more of {', '.join(VARIANTS)}, quick")
    ap.add_argument("--results", type=Path, default=RESULTS)
    ap.add_argument("--markdown", type=Path, default=MARKDOWN)
    a = ap.parse_args(argv)
    sections, by_variant = [], {}
    for variant in a.variant:
        rows = collect(a.runs / variant)
        if not rows:
            print(f"no finished trials under {a.runs / variant}; skipped")
            continue
        by_variant[variant] = rows
        results = a.results / variant
        sections.append(write_variant(rows, variant, results, a.markdown))
    if not sections:
        ap.error(f"no finished trials under {a.runs} for {a.variant}")
    budgets = compare_all(by_variant)
    if budgets:
        sections.append("\n".join(budgets))
    notes = Path(__file__).parent.parent / "NOTES.md"  # hand-written status and findings
    extra = "\n" + notes.read_text() if notes.exists() else ""
    a.markdown.write_text(HEADER + extra + "\n" + "\n".join(sections))
    print(f"{a.markdown} written ({len(by_variant)} variants)")
    return 0


def write_variant(rows: list[RunRow], variant: str, results: Path, md_path: Path) -> str:
    """Write one variant's CSV/JSON/PNG into ``results``; return its markdown section."""
    results.mkdir(parents=True, exist_ok=True)
    t = tables(rows)
    with open(results / "runs.csv", "w", newline="") as f:
        keys = ["system", "method", "seed", "alpha", "alpha_decay", "literal_sign", "budget",
                "trials_done", "complete", "stopped_early", "trials_to_success", "stayed_solved",
                "distance", "time_total", "time_per_trial"]
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(asdict(r) for r in rows)
    (results / "summary.json").write_text(json.dumps(
        {"variant": variant, "tables": t, "tail_cost": {
            f"{r.system}/{r.method}/seed{r.seed}": r.tail_cost for r in rows}},
        indent=1, default=lambda o: None if isinstance(o, float) and math.isnan(o) else o))
    figs = figures(rows, results)
    rel = os.path.relpath(results, Path(md_path).resolve().parent)
    return markdown(t, rows, figs, variant, rel)
