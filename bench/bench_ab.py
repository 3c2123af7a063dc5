"""J + gradient of two or more code trees, alternated in one run: a before/after of a speed change.

Usage:  python bench/bench_ab.py NAME=TREE NAME=TREE ... [--system cartpole] [--n 300]
                                 [--threads 1 2] [--rounds 3] [--repeat 10]

Each TREE is a checkout of this repository (for the code before a change: ``git worktree add
/tmp/before COMMIT``). A full GP is fitted once, by this checkout, to ``n`` random-rollout
transitions of ``system``; then every round measures, in a fresh process per tree and thread
count with that tree first on PYTHONPATH and AEPILCO_THREADS set, J + gradient of the
system's objective (its horizon and RBF centres) at the start policy, best of ``repeat``, and
the exp floor (numpy's exp on one thread over the E(E+1)/2 n^2 H exponentials), the two
timed in turn. The trees take turns within each round, so a slow spell of the machine hits
them alike. Prints the best of all rounds and each tree's speed-up over the first tree.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve()


def fit(system: str, n: int, path: Path) -> None:
    """Fit the full GP the trees share (random rollouts, seed 0) and save it."""
    import numpy as np

    sys.path.insert(0, str(HERE.parent))
    from rollout_data import random_data

    from aepilco_sym.gp.model import fit_gp
    from aepilco_sym.problems import get_problem

    p = get_problem(system)
    X, Y = random_data(p, n, np.random.default_rng(0))
    gp = fit_gp(X, Y, seed=0, n_inducing=max(n, p.n_inducing))  # full GP at any n
    np.savez(path, X=gp.X, beta=gp.beta, iK=gp.iK, hyp=gp.hyp)


def measure_here(system: str, path: Path, repeat: int) -> dict:
    """J + gradient and the exp floor with the aepilco_sym on sys.path (one tree)."""
    import numpy as np
    from threadpoolctl import threadpool_limits

    import aepilco_sym as ae
    from aepilco_sym.gp import GaussianProcess
    from aepilco_sym.problems import get_problem

    from timing import best_times  # bench/, the script's directory

    threadpool_limits(1)
    d = np.load(path)
    gp = GaussianProcess(d["X"], d["beta"], d["iK"], d["hyp"])
    obj = ae.make_objective(get_problem(system), None, None, gp=gp)
    theta = obj.initial_params()

    buf = np.random.default_rng(1).standard_normal(gp.E * (gp.E + 1) // 2 * gp.N ** 2)
    out = np.empty_like(buf)
    t = best_times({"JG": lambda: obj.value_and_grad(theta),
                    "floor": lambda: np.exp(buf, out=out)}, repeat)  # in turn: one spell
    return {"JG_s": t["JG"], "floor_s": obj.H * t["floor"], "H": obj.H}


def measure(tree: Path, system: str, path: Path, threads: int, repeat: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), AEPILCO_THREADS=str(threads),
               OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    out = subprocess.run([sys.executable, str(HERE), "--one", system, str(path), str(repeat)],
                         env=env, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{tree}: the measurement failed\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    if sys.argv[1:2] == ["--one"]:
        system, path, repeat = sys.argv[2], Path(sys.argv[3]), int(sys.argv[4])
        print(json.dumps(measure_here(system, path, repeat)))
        return 0
    ap = argparse.ArgumentParser()
    ap.add_argument("trees", nargs="+", metavar="NAME=TREE")
    ap.add_argument("--system", default="cartpole")
    ap.add_argument("--n", type=int, default=300, help="GP points (a full GP)")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=10)
    a = ap.parse_args()
    trees = {}
    for item in a.trees:
        name, eq, path = item.partition("=")
        if not eq or not (Path(path) / "aepilco_sym").is_dir():
            ap.error(f"{item!r}: give NAME=TREE, TREE a checkout with aepilco_sym/")
        trees[name] = Path(path).resolve()
    best: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "gp.npz"
        fit(a.system, a.n, data)
        for _ in range(a.rounds):
            for threads in a.threads:
                for name, tree in trees.items():
                    r = measure(tree, a.system, data, threads, a.repeat)
                    old = best.get((threads, name), r)
                    best[(threads, name)] = {**r, "JG_s": min(r["JG_s"], old["JG_s"]),
                                             "floor_s": min(r["floor_s"], old["floor_s"])}
    first = next(iter(trees))
    print(f"{a.system}, full GP N = {a.n}, default centres; best of {a.rounds} rounds x "
          f"{a.repeat} evaluations; trees: " + ", ".join(f"{n} = {t}" for n, t in trees.items()))
    print(f"{'threads':>7} {'tree':>10} {'J+g ms':>9} {'floor ms':>9} {'J+g/fl':>7} "
          f"{f'vs {first}':>9}")
    for (threads, name), r in best.items():
        base = best[(threads, first)]["JG_s"]
        print(f"{threads:7d} {name:>10} {1e3 * r['JG_s']:9.1f} {1e3 * r['floor_s']:9.1f} "
              f"{r['JG_s'] / r['floor_s']:7.2f} {base / r['JG_s']:8.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
