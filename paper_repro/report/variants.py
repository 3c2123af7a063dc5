"""PILCO's settings compared on the seeds both variants ran: `reference` (150 line searches,
the learner's default budget, the policy predicted on the latent state) against `paper` (the
paper's budgets), `reference-ramp` (150 reached
over the first trials) against each of them, `reference-noisy` (the policy predicted on
noisy observations) against `reference`, `reference-stuck` (with the stuck rule) against
`reference-noisy`, and `reference-gpramp` (FITC's iterations ramped in) against
`reference-stuck`, and `reference-mixture` (the start mixture in the handed-over search) and
`reference-gpramp-explore-once` (exploring in stuck trials) against `reference-gpramp`."""

from __future__ import annotations

import numpy as np

from ..configs import BUDGET_RAMP
from .rows import RunRow
from .stats import paired_trials

#: the variants compared, (new, old), and how the table names each
PAIRS = (("reference", "paper"), ("reference-ramp", "reference"), ("reference-ramp", "paper"),
         ("reference-noisy", "reference"), ("reference-stuck", "reference-noisy"),
         ("reference-explore", "reference-noisy"), ("reference-explore-once", "reference-noisy"),
         ("reference-gpramp", "reference-stuck"), ("reference-mixture", "reference-gpramp"),
         ("reference-gpramp-explore-once", "reference-gpramp"))
LABELS = {"reference": "150", "paper": "paper", "reference-ramp": "ramp",
          "reference-noisy": "noisy", "reference-stuck": "stuck",
          "reference-explore": "explore", "reference-explore-once": "explore-once",
          "reference-gpramp": "gp-ramp", "reference-mixture": "mixture",
          "reference-gpramp-explore-once": "gp-ramp explore-once"}
TITLES = {"reference": "`reference` (150)", "paper": "`paper`",
          "reference-ramp": f"`reference-ramp` (150 reached over the first {BUDGET_RAMP} "
                            "trials)",
          "reference-noisy": "`reference-noisy` (150, the policy predicted on noisy "
                             "observations)",
          "reference-stuck": "`reference-stuck` (`reference-noisy` with the stuck rule: "
                             "fresh starts once 3 failed trials barely lowered J)",
          "reference-explore": "`reference-explore` (`reference-noisy` whose stuck trials "
                               "add the information-gain term until the first success)",
          "reference-explore-once": "`reference-explore-once` (`reference-noisy` that adds "
                                    "the information-gain term in its stuck trials only)",
          "reference-gpramp": "`reference-gpramp` (`reference-stuck` with FITC's iterations "
                              "ramped in after the switch: ceil(100 (N - M) / M))",
          "reference-mixture": "`reference-mixture` (`reference-gpramp` whose last search "
                               "averages J over the start mixture: the learner's defaults)",
          "reference-gpramp-explore-once": "`reference-gpramp-explore-once` "
                                           "(`reference-gpramp` that adds the information-gain "
                                           "term in every other stuck trial)"}


def _final(runs: list[RunRow]) -> str:
    """Median [IQR] share of 100 start states the final policies solve, or '-'."""
    x = [100 * r.final_eval for r in runs if r.final_eval is not None]
    if not x:
        return "-"
    q1, q2, q3 = np.percentile(x, [25, 50, 75])
    return f"{q2:.0f}% [{q1:.0f}, {q3:.0f}]"


def compare(rows: dict[str, list[RunRow]], pair: tuple[str, str] = PAIRS[0]) -> list[str]:
    """Markdown lines of one comparison; ``rows`` maps a variant to its rows. Per system with
    at least two seeds complete in both: solved, median trials (failures counted as the
    budget + 1), on how many seeds each needed fewer trials, and the paired Wilcoxon p."""
    new, old = ({r.system: {} for r in rows.get(v, [])} for v in pair)
    for v, table in zip(pair, (new, old), strict=True):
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
        final = [_final([x[system][s] for s in seeds]) for x in (new, old)]
        lines.append(f"| {system} | {len(seeds)} | {solved[0]} / {solved[1]} | "
                     f"{np.median(a):g} / {np.median(b):g} | {int(np.sum(d < 0))} / "
                     f"{int(np.sum(d > 0))} / {int(np.sum(d == 0))} | {p:.2g} | "
                     f"{final[0]} / {final[1]} |")
    if not lines:
        return []
    n, o = (LABELS.get(v, v) for v in pair)
    return [f"## PILCO's settings: {TITLES.get(pair[0], pair[0])} against "
            f"{TITLES.get(pair[1], pair[1])}", "",
            "Paired seeds complete in both variants; trials to success with failures counted "
            "as the trial budget + 1.", "",
            f"| system | seeds | solved ({n} / {o}) | median trials ({n} / {o}) | "
            f"seeds where {n} needed fewer / more / the same | paired Wilcoxon p | "
            f"final policies, share of 100 start states ({n} / {o}) |",
            "|---|---|---|---|---|---|---|", *lines, ""]


def compare_all(rows: dict[str, list[RunRow]]) -> list[str]:
    """The lines of every comparison in PAIRS that has paired seeds."""
    return [line for pair in PAIRS for line in compare(rows, pair)]
