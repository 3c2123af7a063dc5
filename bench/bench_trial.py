"""What one learning trial costs on each system at the largest data size of a 40-trial run.

Usage:  python bench/bench_trial.py [--systems cartpole pendubot ...] [--budgets 30 150]
                                    [--threads T] [--rule WINDOW:RTOL]

Data: random rollouts of the system (as the learner's first trial) up to N transitions
(cart pole 600, pendubot 2400, double pendulum 600, cart double pendulum 4000; FITC with the
system's inducing-input count). Per system it prints:

  GP s        the learner's refit: FITC (or full GP) on N points, warm-started from a fit on
              the N - H points of the trial before (its hyperparameters and inducing inputs);
              ``--rule`` turns on GPTrainSettings' progress rule for both fits
  J+g ms      objective value and gradient at the start policy (the system's RBF policy with
              its default centres), best of 5, with the exp floor (numpy, one thread: the
              E(E+1)/2 M^2 H exponentials) timed in turn with it, and the ratio
  LS B s      one policy search of B line searches (the default search, bfgs-wp)
  trial s     GP refit + the largest-budget search + a rollout on the plant

The GP block uses ``--threads`` threads (AEPILCO_THREADS), BLAS one thread.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

SIZES = {"cartpole": 600, "pendubot": 2400, "double_pendulum": 600,
         "cart_double_pendulum": 4000}

ap = argparse.ArgumentParser()
ap.add_argument("--systems", nargs="+", default=list(SIZES), choices=list(SIZES))
ap.add_argument("--budgets", nargs="+", type=int, default=[30, 150])
ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
ap.add_argument("--rule", default=None, help="GP progress rule WINDOW:RTOL (default: off)")
args = ap.parse_args()
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"
os.environ["AEPILCO_THREADS"] = str(args.threads)
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from rollout_data import random_data  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

import aepilco_sym as ae  # noqa: E402
from aepilco_sym.gp import GPTrainSettings  # noqa: E402
from aepilco_sym.gp.model import fit_gp  # noqa: E402
from aepilco_sym.learning import LearnerConfig, optimize_policy  # noqa: E402
from aepilco_sym.plant import simulate  # noqa: E402
from aepilco_sym.policy import actions  # noqa: E402
from aepilco_sym.problems import get_problem  # noqa: E402

from timing import best_times  # noqa: E402


def one(system: str) -> str:
    p = get_problem(system)
    N, H = SIZES[system], p.horizon
    rng = np.random.default_rng(0)
    X, Y = random_data(p, N, rng)
    cfg = LearnerConfig()
    rule = {} if args.rule is None else dict(
        zip(("stop_window", "stop_rtol"), (int(args.rule.split(":")[0]),
                                            float(args.rule.split(":")[1])), strict=True))

    def settings(n):
        cap = cfg.fitc_max_iter if n > p.n_inducing else cfg.gp_max_iter
        return GPTrainSettings(max_iter=cap, **rule)

    prev = fit_gp(X[:N - H], Y[:N - H], seed=0, n_inducing=p.n_inducing,
                  settings=settings(N - H))
    t = time.perf_counter()
    gp = fit_gp(X, Y, seed=1, hyp0=prev.hyp, n_inducing=p.n_inducing, settings=settings(N),
                Xu0=prev.X if prev.sparse else None)
    t_gp = time.perf_counter() - t
    obj = ae.make_objective(p, None, None, gp=gp)
    theta0 = obj.initial_params()
    E, M = gp.E, gp.N
    buf = np.random.default_rng(1).standard_normal(E * (E + 1) // 2 * M * M)
    out = np.empty_like(buf)
    t = best_times({"jg": lambda: obj.value_and_grad(theta0),
                    "floor": lambda: np.exp(buf, out=out)}, 5)
    t_jg, floor = t["jg"], obj.H * t["floor"]
    searches = []
    theta = theta0
    for b in args.budgets:
        t = time.perf_counter()
        theta = optimize_policy(obj, theta0, max_iter=b).theta
        searches.append(time.perf_counter() - t)
    t = time.perf_counter()
    simulate(p, p.m0, lambda x, _t: actions(p, obj.policy, theta, x)[0], H, rng)
    t_roll = time.perf_counter() - t
    model = f"FITC M={M}" if gp.sparse else "full"
    return (f"{system:>21} {N:5d} {model:>10} {t_gp:7.1f} {1e3 * t_jg:8.1f} {1e3 * floor:8.1f} "
            f"{t_jg / floor:6.1f} " + " ".join(f"{s:8.1f}" for s in searches)
            + f" {t_gp + searches[-1] + t_roll:8.1f}")


def main() -> int:
    threadpool_limits(1)
    print(f"GP block threads {args.threads}, BLAS 1; GP progress rule {args.rule or 'off'}; "
          "default search bfgs-wp")
    print(f"{'system':>21} {'N':>5} {'model':>10} {'GP s':>7} {'J+g ms':>8} {'floor ms':>8} "
          f"{'ratio':>6} " + " ".join(f"{f'LS {b} s':>8}" for b in args.budgets)
          + f" {'trial s':>8}")
    for system in args.systems:
        print(one(system), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
