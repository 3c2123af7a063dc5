"""Paired comparison of two run roots (cart pole or any system): trials to success, the
final policy's share of 100 start states (eval.json), CPU seconds per trial.

    python bench/results/noisy-input/compare.py NEW_ROOT OLD_ROOT [--budget 15]

Each ROOT holds seedK/ folders (config.json, trials.jsonl, eval.json). Failures count as
budget + 1 trials.
"""
import argparse
import json
from pathlib import Path

import numpy as np
from scipy.stats import wilcoxon


def runs(root: Path) -> dict:
    out = {}
    for d in sorted(root.glob("seed*")):
        if not (d / "eval.json").exists():
            continue  # unfinished
        t = [json.loads(line) for line in open(d / "trials.jsonl")][1:]
        out[int(d.name[4:])] = {
            "tts": next((r["trial"] for r in t if r["success"]), None),
            "eval": json.load(open(d / "eval.json"))["success_rate"],
            "marks": "".join("S" if r["success"] else "." for r in t),
            "cpu": float(np.mean([r["t_cpu"] for r in t]))}
    return out


ap = argparse.ArgumentParser()
ap.add_argument("new", type=Path)
ap.add_argument("old", type=Path)
ap.add_argument("--budget", type=int, default=15)
a = ap.parse_args()
new, old = runs(a.new), runs(a.old)
seeds = sorted(set(new) & set(old))
print("| seed | new: trials to success | solved trials | final policy | old: trials to success "
      "| solved trials | final policy |\n|---|---|---|---|---|---|---|")
for s in seeds:
    n, o = new[s], old[s]
    print(f"| {s} | {n['tts']} | {n['marks']} | {100 * n['eval']:.0f}% | {o['tts']} | "
          f"{o['marks']} | {100 * o['eval']:.0f}% |")
tn = np.array([new[s]["tts"] or a.budget + 1 for s in seeds])
to = np.array([old[s]["tts"] or a.budget + 1 for s in seeds])
en = np.array([new[s]["eval"] for s in seeds])
eo = np.array([old[s]["eval"] for s in seeds])


def p(x, y):
    return wilcoxon(x, y).pvalue if np.any(x != y) else 1.0


def q(x):
    return "{:.0f}% [{:.0f}, {:.0f}]".format(*np.percentile(100 * x, [50, 25, 75]))


print(f"\n{len(seeds)} paired seeds. Solved: new {sum(new[s]['tts'] is not None for s in seeds)}, "
      f"old {sum(old[s]['tts'] is not None for s in seeds)}. Trials to success median "
      f"{np.median(tn):g} / {np.median(to):g}; new fewer on {int(np.sum(tn < to))}, more on "
      f"{int(np.sum(tn > to))}, same on {int(np.sum(tn == to))}; paired Wilcoxon p = "
      f"{p(tn, to):.2g}.")
print(f"Final policies: new {q(en)}, old {q(eo)}; >= 95%: new {int(np.sum(en >= 0.95))}, old "
      f"{int(np.sum(eo >= 0.95))}; new higher on {int(np.sum(en > eo))}, lower on "
      f"{int(np.sum(en < eo))}; paired Wilcoxon p = {p(en, eo):.2g}.")
print("Stayed solved after the first success: new "
      f"{sum('.' not in new[s]['marks'][(new[s]['tts'] or 99) - 1:] for s in seeds)}, old "
      f"{sum('.' not in old[s]['marks'][(old[s]['tts'] or 99) - 1:] for s in seeds)}.")
print(f"CPU seconds per trial: new {np.mean([new[s]['cpu'] for s in seeds]):.1f}, old "
      f"{np.mean([old[s]['cpu'] for s in seeds]):.1f}.")
