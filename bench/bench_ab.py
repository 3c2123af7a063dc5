"""J + gradient of two or more code trees, alternated in one run: a before/after of a speed change.

Usage:  python bench/bench_ab.py NAME=TREE NAME=TREE ... [--config '[300, null, "compiled"]' ...]
                                 [--threads 1 2] [--rounds 3] [--repeat 15]

Each TREE is a checkout of this repository (for the code before a change: ``git worktree add
/tmp/before COMMIT``). Every round runs bench_objective.py's one-configuration measurement
(cart pole, H = 40, 100 centres; a configuration is [N, M or null, kernel]) in a fresh
process per tree, configuration and thread count, with that tree first on PYTHONPATH and
AEPILCO_THREADS set. The trees take turns within each round, so a slow spell of the machine
hits them alike. Prints the best J + gradient and J of every round's best-of-``repeat``, the
exp floor and each tree's speed-up over the first tree. (J is Objective.value, the breakdown
Function: with the paper's term it also runs the information-gain probe of every step, so it
is not the forward half of J + gradient, which is what the policy search evaluates.)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path


def measure(tree: Path, config: list, threads: int, repeat: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), AEPILCO_THREADS=str(threads))
    out = subprocess.run([sys.executable, str(tree / "bench" / "bench_objective.py"), "--one",
                          json.dumps(config), "--repeat", str(repeat)], env=env,
                         capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{tree}: bench_objective.py failed\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("trees", nargs="+", metavar="NAME=TREE")
    ap.add_argument("--config", nargs="+", default=['[300, null, "compiled"]'])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=15)
    a = ap.parse_args()
    trees = {}
    for item in a.trees:
        name, eq, path = item.partition("=")
        if not eq or not (Path(path) / "bench" / "bench_objective.py").is_file():
            ap.error(f"{item!r}: give NAME=TREE, TREE a checkout with bench/bench_objective.py")
        trees[name] = Path(path).resolve()
    configs = [json.loads(c) for c in a.config]
    best: dict = {}
    for _ in range(a.rounds):
        for threads in a.threads:
            for config in configs:
                for name, tree in trees.items():
                    r = measure(tree, config, threads, a.repeat)
                    key = (json.dumps(config), threads, name)
                    old = best.get(key, {})
                    best[key] = {k: min(r[k], old.get(k, r[k]))
                                 for k in ("JG_s", "J_s", "exp_floor_s")}
    first = next(iter(trees))
    print(f"best of {a.rounds} rounds x {a.repeat} evaluations; trees: "
          + ", ".join(f"{n} = {t}" for n, t in trees.items()))
    print(f"{'config':>22} {'thr':>3} {'tree':>10} {'J+g ms':>8} {'J ms':>8} {'floor ms':>8} "
          f"{'J+g/fl':>7} {f'vs {first}':>9}")
    for (config, threads, name), r in best.items():
        base = best[(config, threads, first)]["JG_s"]
        print(f"{config:>22} {threads:3d} {name:>10} {1e3 * r['JG_s']:8.1f} "
              f"{1e3 * r['J_s']:8.1f} {1e3 * r['exp_floor_s']:8.1f} "
              f"{r['JG_s'] / r['exp_floor_s']:7.2f} {base / r['JG_s']:8.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
