"""Policy searches compared on the shared cart-pole instance (../shared/bench), over many starts.

Usage:  python bench/bench_policy_search.py [--methods lbfgsb bfgs-wp] [--starts 11]
                                            [--budget 150] [--instance PATH] [--threads 1]

The instance fixes the GP (200 transitions, fixed hyperparameters) and a 10-centre start policy;
the original package reaches J = 9.23 from it in 150 line searches (25.67 with one BLAS thread,
251 s under Octave). Where a search leaves the cost plateau is sensitive to round-off, so every
method runs from the shared start and from starts - 1 perturbed by 1e-6 (relative, seeded), and
the median is what counts. Prints J per start, median, evaluations, seconds, and how many
searches left the plateau (J < 20).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ap = argparse.ArgumentParser()
ap.add_argument("--methods", nargs="+", default=["lbfgsb", "bfgs-wp"])
ap.add_argument("--starts", type=int, default=11)
ap.add_argument("--budget", type=int, default=150, help="line searches per search")
ap.add_argument("--threads", type=int, default=1)
ap.add_argument("--stall", type=float, nargs=2, default=None, metavar=("WINDOW", "REL_TOL"),
                help="bfgs-wp's progress rule (the budget is then its cap)")
ap.add_argument("--instance", type=Path, default=None,
                help="default: ../shared/bench/cartpole-policy-search.npz")
args = ap.parse_args()
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = str(args.threads)

import numpy as np  # noqa: E402
from shared_instance import INSTANCE, perturbed_starts, shared_objective  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from aepilco_sym.learning import optimize_policy  # noqa: E402

PLATEAU = 20.0  # J below this: the search left the cost plateau (J0 = 39.9, the original 9.2)
REFERENCE = {"J": 9.2334, "seconds": 251.0}


def main() -> int:
    threadpool_limits(args.threads)
    instance = INSTANCE if args.instance is None else args.instance
    if not instance.exists():
        print(f"no instance at {instance}", file=sys.stderr)
        return 2
    obj, theta0, d = shared_objective(instance)
    J0 = obj.value(theta0)
    print(f"instance {instance.name}: J0 = {J0:.6f} (file: {float(d['J0']):.6f}); "
          f"{args.threads} thread(s); budget {args.budget} line searches; "
          f"original package: J = {REFERENCE['J']} in {REFERENCE['seconds']:.0f} s")
    starts = perturbed_starts(theta0, args.starts)
    obj.value_and_grad(theta0)  # build and warm up
    print(f"{'method':>8} {'median J':>9} {'min J':>8} {'max J':>8} {'left':>5} {'evals':>6} "
          f"{'s/search':>8} {'vs orig s':>9}  J per start")
    for method in args.methods:
        Js, evals, secs = [], [], []
        for th in starts:
            t = time.perf_counter()
            stall = None if args.stall is None or method != "bfgs-wp" else (
                int(args.stall[0]), args.stall[1])
            r = optimize_policy(obj, th, method=method, max_iter=args.budget, stall=stall)
            secs.append(time.perf_counter() - t)
            Js.append(r.J)
            evals.append(r.n_eval)
        Js = np.array(Js)
        print(f"{method:>8} {np.median(Js):9.3f} {Js.min():8.3f} {Js.max():8.3f} "
              f"{int(np.sum(Js < PLATEAU)):2d}/{len(Js):<2d} {int(np.median(evals)):6d} "
              f"{np.median(secs):8.2f} {REFERENCE['seconds'] / np.median(secs):8.1f}x  "
              + " ".join(f"{j:.2f}" for j in Js), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
