"""Seconds per policy optimisation on the cart pole (L-BFGS-B and IPOPT, compiled kernel).

Usage:  python bench/bench_optimise.py [--iters K] [--sizes 100 300]

Synthetic GP data (tests/reference/synthetic.py) at fixed hyperparameters, H = 40, 100 RBF centres,
K iterations of each optimiser from the same start; BLAS threads limited to 1.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # tests/reference
import aepilco_sym as ae  # noqa: E402
from aepilco_sym.learning import optimize_policy  # noqa: E402
from aepilco_sym.problems import CARTPOLE  # noqa: E402

from reference.synthetic import cartpole_gp_data  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--iters", type=int, default=50)
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 300])
    a = ap.parse_args()
    threadpool_limits(1)
    print(f"threads 1; cart pole, H = 40, 100 centres, {a.iters} iterations")
    print(f"{'N':>5} {'method':>7} {'seconds':>8} {'s/iter':>7} {'evals':>6} {'J0':>8} "
          f"{'J':>8}  status")
    for N in a.sizes:
        X, Y, hyp = cartpole_gp_data(np.random.default_rng(0), N, angle_range=4.0)
        obj = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=100)
        obj.value_and_grad(obj.initial_params())  # compile and warm up
        for method in ("lbfgsb", "bfgs-wp", "ipopt"):
            t = time.perf_counter()
            r = optimize_policy(obj, obj.initial_params(), method=method, max_iter=a.iters)
            dt = time.perf_counter() - t
            print(f"{N:5d} {method:>7} {dt:8.2f} {dt / max(r.n_iter, 1):7.3f} {r.n_eval:6d} "
                  f"{r.J0:8.3f} {r.J:8.3f}  {r.status}")


if __name__ == "__main__":
    main()
