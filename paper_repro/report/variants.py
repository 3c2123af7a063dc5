"""The line-search budgets compared: PILCO in variant `reference` (150 line searches, the
learner's default) against variant `paper` (the paper's budgets), on the seeds both ran."""

from __future__ import annotations

import numpy as np

from .rows import RunRow
from .stats import paired_trials

#: the variants compared, (new, old)
PAIR = ("reference", "paper")


def compare(rows: dict[str, list[RunRow]]) -> list[str]:
    """Markdown lines of the comparison; ``rows`` maps a variant to its rows. Per system with
    at least two seeds complete in both: solved, median trials (failures counted as the
    budget + 1), on how many seeds each needed fewer trials, and the paired Wilcoxon p."""
    new, old = ({r.system: {} for r in rows.get(v, [])} for v in PAIR)
    for v, table in zip(PAIR, (new, old), strict=True):
        for r in rows.get(v, []):
            if r.method == "pilco" and r.complete:
                table[r.system][r.seed] = r
    lines = []
    for system in new:
        seeds = sorted(set(new[system]) & set(old.get(system, {})))
        if len(seeds) < 2:
            continue
        a, b, p = paired_trials([new[system][s] for s in seeds],
                                [old[system][s] for s in seeds])
        d = a - b
        solved = [sum(x[system][s].trials_to_success is not None for s in seeds)
                  for x in (new, old)]
        lines.append(f"| {system} | {len(seeds)} | {solved[0]} / {solved[1]} | "
                     f"{np.median(a):g} / {np.median(b):g} | {int(np.sum(d < 0))} / "
                     f"{int(np.sum(d > 0))} / {int(np.sum(d == 0))} | {p:.2g} |")
    if not lines:
        return []
    return ["## PILCO's line-search budget: `reference` (150) against `paper`", "",
            "Paired seeds complete in both variants; trials to success with failures counted "
            "as the trial budget + 1.", "",
            "| system | seeds | solved (150 / paper) | median trials (150 / paper) | "
            "seeds where 150 needed fewer / more / the same | paired Wilcoxon p |",
            "|---|---|---|---|---|---|", *lines, ""]
