"""GP training seconds of the paired fitc_ramp runs: reference-gpramp against reference-stuck
started from the same trials before the switch to FITC (paper_repro/runs/).

Usage (repository root):  python bench/results/gp-training/ramp_grid.py SYSTEM

Per seed: trials to success of each (- : not solved), the trial of the switch (the first fit
on more than M points), t_gp of the trial before it and of the switch trial, and each run's
mean t_gp over its trials with M < N < 2M (where the ramp caps FITC below fitc_max_iter).
"""

import json
import sys
from pathlib import Path

import numpy as np

from aepilco_sym.problems import get_problem

ROOT = Path(__file__).resolve().parents[3] / "paper_repro" / "runs"


def records(variant: str, system: str, seed: str) -> list[dict]:
    path = ROOT / variant / system / "pilco" / seed / "trials.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def main(system: str) -> None:
    M = get_problem(system).n_inducing
    print(f"{system} (M = {M}): trials to success ramp / fixed; t_gp s before the switch, at "
          "it (ramp / fixed); mean t_gp s over M < N < 2M (ramp / fixed)")
    ratios = []
    for seed_dir in sorted((ROOT / "reference-gpramp" / system / "pilco").glob("seed*"),
                           key=lambda p: int(p.name[4:])):
        a, b = (records(v, system, seed_dir.name) for v in ("reference-gpramp", "reference-stuck"))
        if not a or not b:
            continue
        won = [next((r["trial"] for r in x if r.get("success")), "-") for x in (a, b)]
        sw = next((i for i, r in enumerate(a) if r["n_train"] > M), None)
        line = f"{seed_dir.name:>7} success {won[0]!s:>2} / {won[1]!s:>2}"
        if sw is not None and sw < len(b):
            window = [[r["t_gp"] for r in x if M < r["n_train"] < 2 * M] for x in (a, b)]
            ratios.append(a[sw]["t_gp"] / a[sw - 1]["t_gp"])
            line += (f" | switch at trial {sw} (N = {a[sw]['n_train']}): {a[sw - 1]['t_gp']:.2f} "
                     f"-> {a[sw]['t_gp']:.2f} / {b[sw]['t_gp']:.2f} s | window "
                     f"{np.mean(window[0]):.2f} / {np.mean(window[1]):.2f} s "
                     f"({len(window[0])} / {len(window[1])} trials)")
        else:
            line += " | no trial past the switch"
        print(line)
    if ratios:
        print(f"t_gp at the switch over the trial before, ramp: median {np.median(ratios):.1f}x, "
              f"max {max(ratios):.1f}x")


if __name__ == "__main__":
    main(sys.argv[1])
