"""Policy searches compared on replayed trials of all four systems.

Usage:
    python bench/bench_replay_search.py make    [--out DIR]   # record the trials (minutes)
    python bench/bench_replay_search.py compare [--out DIR] [--methods lbfgsb bfgs-wp]
                                                [--budget K] [--stall W TOL]

``make`` runs short PILCO learning runs with the reproduction's paper settings (cart pole 5
trials, pendubot 6, double pendulum 6, cart double pendulum 3; seed 0; plots off) into DIR
(default ~/aepilco-replay-set). Every finished trial is a recorded policy search: its GP
(saved hyperparameters, inducing inputs) and its start (the previous trial's policy).
``compare`` replays each recorded search (runs.replay_trial) with every method from the same
start and budget (the run's own line-search budget unless --budget), and prints J0, the J
each method reaches, its evaluations and seconds, then per system and overall: the median J
decrease relative to L-BFGS-B's, how often each method is best, and how often a search ends
within 2 % of J0 (a search that stays where it started: plateau or early stop).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # paper_repro's settings

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from aepilco_sym.learning import optimize_policy  # noqa: E402
from aepilco_sym.problems import PROBLEMS  # noqa: E402
from aepilco_sym.runs import load_trials, replay_trial, run_to_folder  # noqa: E402
from paper_repro.configs import make_config  # noqa: E402

TRIALS = {"cartpole": 5, "pendubot": 6, "double_pendulum": 6, "cart_double_pendulum": 3}
DEFAULT_OUT = Path.home() / "aepilco-replay-set"


def make(out: Path) -> None:
    for system, trials in TRIALS.items():
        cfg = make_config(system, "pilco", 0)
        cfg = type(cfg).from_dict(cfg.to_dict() | {"trials": trials, "stop_after_success": None})
        t = time.perf_counter()
        recs = run_to_folder(PROBLEMS[system], cfg, out / system, plots=False)
        print(f"{system}: {recs[-1].trial} trials recorded in {time.perf_counter() - t:.0f} s",
              flush=True)


def compare(out: Path, methods, budget, stall) -> None:
    rows = []
    print(f"{'system':>20} {'trial':>5} {'J0':>8} " + " ".join(
        f"{m + ' J':>12} {'evals':>5} {'s':>5}" for m in methods), flush=True)
    for system in TRIALS:
        run = out / system
        if not (run / "trials.jsonl").exists():
            print(f"{run}: not recorded (run 'make' first)", file=sys.stderr)
            continue
        for rec in load_trials(run)[1:]:
            rp = replay_trial(run, rec.trial)
            K = budget or rp.config.search_budget(rec.trial)
            J0 = rp.objective.value(rp.start)
            res = {}
            for m in methods:
                t = time.perf_counter()
                r = optimize_policy(rp.objective, rp.start, method=m, max_iter=K,
                                    stall=stall if m == "bfgs-wp" else None)
                res[m] = (r.J, r.n_eval, time.perf_counter() - t)
            rows.append((system, rec.trial, J0, res))
            print(f"{system:>20} {rec.trial:5d} {J0:8.3f} " + " ".join(
                f"{res[m][0]:12.3f} {res[m][1]:5d} {res[m][2]:5.1f}" for m in methods),
                flush=True)
    _summary(rows, methods)


def _summary(rows, methods) -> None:
    base = methods[0]
    print(f"\nper system and overall ({len(rows)} searches); gain = (J_{base} - J) / "
          f"(J0 - J_{base}), the extra decrease relative to {base}'s own")
    for system in [*TRIALS, "all"]:
        sel = [r for r in rows if system in ("all", r[0])]
        if not sel:
            continue
        parts = []
        for m in methods:
            stuck = np.mean([(r[2] - r[3][m][0]) < 0.02 * abs(r[2]) for r in sel])
            best = np.mean([r[3][m][0] <= min(r[3][k][0] for k in methods) + 1e-9
                            for r in sel])
            gain = np.median([(r[3][base][0] - r[3][m][0]) / max(r[2] - r[3][base][0], 1e-9)
                              for r in sel])
            secs = np.median([r[3][m][2] for r in sel])
            parts.append(f"{m}: best {best:4.0%}, stuck {stuck:4.0%}, gain {gain:+.2f}, "
                         f"{secs:.1f} s")
        print(f"{system:>20} ({len(sel):2d}): " + " | ".join(parts))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=("make", "compare"))
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--methods", nargs="+", default=["lbfgsb", "bfgs-wp"])
    ap.add_argument("--budget", type=int, default=None)
    ap.add_argument("--stall", type=float, nargs=2, default=None, metavar=("W", "TOL"))
    a = ap.parse_args()
    threadpool_limits(1)
    if a.what == "make":
        make(a.out)
    else:
        stall = None if a.stall is None else (int(a.stall[0]), a.stall[1])
        compare(a.out, a.methods, a.budget, stall)
    return 0


if __name__ == "__main__":
    sys.exit(main())
