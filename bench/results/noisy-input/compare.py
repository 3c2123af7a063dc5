"""Paired comparison of PILCO in two variant roots: trials to success, the final policy's
share of 100 start states (eval.json), CPU seconds per trial.

    python bench/results/noisy-input/compare.py NEW_ROOT OLD_ROOT --system SYSTEM

Each ROOT is laid out as a paper_repro variant (SYSTEM/pilco/seedK/ with config.json,
trials.jsonl, eval.json) and read by the report's own collect; failures count as the trial
budget + 1 (paper_repro.report.stats.paired_trials).
"""
import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.stats import wilcoxon

from aepilco_sym.runs.folder import load_trials

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))  # the repository: paper_repro
from paper_repro.report.rows import collect
from paper_repro.report.stats import paired_trials

ap = argparse.ArgumentParser()
ap.add_argument("new", type=Path)
ap.add_argument("old", type=Path)
ap.add_argument("--system", required=True)
a = ap.parse_args()
new, old = ({r.seed: r for r in collect(root) if r.system == a.system and r.method == "pilco"
             and r.complete and r.final_eval is not None} for root in (a.new, a.old))
seeds = sorted(set(new) & set(old))


def marks(root: Path, seed: int) -> str:
    recs = load_trials(root / a.system / "pilco" / f"seed{seed}", arrays=False)
    return "".join("S" if r.success else "." for r in recs[1:])


print("| seed | new: trials to success | solved trials | final policy | old: trials to success "
      "| solved trials | final policy |\n|---|---|---|---|---|---|---|")
for s in seeds:
    n, o = new[s], old[s]
    print(f"| {s} | {n.trials_to_success} | {marks(a.new, s)} | {100 * n.final_eval:.0f}% | "
          f"{o.trials_to_success} | {marks(a.old, s)} | {100 * o.final_eval:.0f}% |")
tn, to, p_trials = paired_trials([new[s] for s in seeds], [old[s] for s in seeds])
en, eo = (np.array([x[s].final_eval for s in seeds]) for x in (new, old))
p_eval = float(wilcoxon(en, eo).pvalue) if np.any(en != eo) else 1.0


def q(x):
    return "{:.0f}% [{:.0f}, {:.0f}]".format(*np.percentile(100 * x, [50, 25, 75]))


print(f"\n{len(seeds)} paired seeds. Solved: new "
      f"{sum(new[s].trials_to_success is not None for s in seeds)}, old "
      f"{sum(old[s].trials_to_success is not None for s in seeds)}. Trials to success median "
      f"{np.median(tn):g} / {np.median(to):g}; new fewer on {int(np.sum(tn < to))}, more on "
      f"{int(np.sum(tn > to))}, same on {int(np.sum(tn == to))}; paired Wilcoxon p = "
      f"{p_trials:.2g}.")
print(f"Final policies: new {q(en)}, old {q(eo)}; >= 95%: new {int(np.sum(en >= 0.95))}, old "
      f"{int(np.sum(eo >= 0.95))}; new higher on {int(np.sum(en > eo))}, lower on "
      f"{int(np.sum(en < eo))}; paired Wilcoxon p = {p_eval:.2g}.")
print(f"Stayed solved after the first success: new {sum(new[s].stayed_solved for s in seeds)}, "
      f"old {sum(old[s].stayed_solved for s in seeds)}.")


def cpu(rows) -> str:
    """Mean CPU seconds per trial, or 'not recorded' (runs from before t_cpu)."""
    per = [rows[s].cpu_per_trial for s in seeds]
    return "not recorded" if None in per else f"{np.mean(per):.1f}"


print(f"CPU seconds per trial: new {cpu(new)}, old {cpu(old)}.")
