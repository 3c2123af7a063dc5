"""Objective speed on the cart pole: CasADi graph (pure and with the compiled kernel) vs numpy.

Usage:  python bench/bench_objective.py [--quick] [--repeat R]

Prints, per configuration (full GP at N = 100/200/300; FITC at M = 300 inducing inputs with
N = 600 data; H = 40; 100 RBF centres): build time, J time, J+gradient time, peak RSS of a
fresh process, the "exp floor" (numpy time for the E(E+1)/2 N^2 H exponentials exact moment
matching needs, timed in turn with J and J+gradient) and every time as a ratio to it, and a
plain-numpy forward J (numpy_ref).
Each configuration runs in its own subprocess so peak memory is its own. BLAS/OpenMP threads
are limited to 1 (threadpoolctl + environment) and stated in the output.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # tests/reference


def run_one(N: int, sparse_M: int | None, kernel: str, repeat: int) -> dict:
    import resource

    import numpy as np
    from threadpoolctl import threadpool_limits

    import aepilco_sym as ae
    from aepilco_sym import gp as gp_train
    from aepilco_sym.gp import GaussianProcess
    from aepilco_sym.problems import get_problem

    from reference import numpy_ref
    from reference.synthetic import cartpole_gp_data
    from timing import best_time, best_times

    threadpool_limits(1)
    rng = np.random.default_rng(0)
    p = get_problem("cartpole")
    X, Y, hyp = cartpole_gp_data(rng, N, angle_range=4.0)
    if sparse_M:
        Xu = X[rng.choice(N, sparse_M, replace=False)]  # timing only: no FITC training
        beta, iK = gp_train.precompute_fitc(X, Y, Xu, hyp)
        gp = GaussianProcess(Xu, beta, iK, hyp, sparse=True)
    else:
        beta, iK = gp_train.precompute_full(X, Y, hyp)
        gp = GaussianProcess(X, beta, iK, hyp)
    t = time.perf_counter()
    obj = ae.make_objective(p, None, None, gp=gp, n_centres=100, backend=kernel)
    build = time.perf_counter() - t
    theta = obj.initial_params()
    n = gp.N
    buf = np.random.default_rng(1).standard_normal(10 * n * n)  # E(E+1)/2 = 10 pairs
    out = np.empty_like(buf)
    t = best_times({"J": lambda: obj.value(theta), "JG": lambda: obj.value_and_grad(theta),
                    "exp": lambda: np.exp(buf, out=out)}, repeat)  # in turn: one spell
    t_J, t_JG, t_exp = t["J"], t["JG"], 40 * t["exp"]
    gpd = {"X": gp.X, "beta": gp.beta, "iK": gp.iK, "hyp": gp.hyp}
    t_np = best_time(lambda: numpy_ref.rollout_cost(theta, p, gpd, H=40, n_centres=100),
                 max(1, repeat // 2))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"N": N, "M": sparse_M, "kernel": kernel, "build_s": build, "J_s": t_J,
            "JG_s": t_JG, "numpy_J_s": t_np, "exp_floor_s": t_exp, "peak_rss_MB": rss}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="N = 100 only")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--one", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one:
        N, M, kernel = json.loads(a.one)
        print(json.dumps(run_one(N, M, kernel, a.repeat)))
        return
    configs = [(100, None), (200, None), (300, None), (600, 300)]
    if a.quick:
        configs = configs[:1]
    print(f"threads: OMP/OPENBLAS/MKL_NUM_THREADS = {os.environ['OMP_NUM_THREADS']}, "
          "threadpoolctl limit 1; cart pole, H = 40, 100 RBF centres; best of "
          f"{a.repeat} runs; peak RSS per fresh process")
    hdr = (f"{'config':>16} {'kernel':>8} {'build s':>8} {'J ms':>8} {'J+g ms':>8} "
           f"{'numpy J':>8} {'exp floor':>9} {'J/fl':>6} {'J+g/fl':>7} {'np/fl':>6} {'RSS MB':>7}")
    print(hdr)
    for N, M in configs:
        for kernel in ("graph", "compiled"):
            out = subprocess.run([sys.executable, __file__, "--one", json.dumps([N, M, kernel]),
                                  "--repeat", str(a.repeat)], capture_output=True, text=True)
            if out.returncode != 0:
                print(f"N={N} M={M} {kernel}: failed\n{out.stderr[-2000:]}")
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            fl = r["exp_floor_s"]
            name = f"full N={N}" if not M else f"FITC M={M} N={N}"
            print(f"{name:>16} {kernel:>8} {r['build_s']:8.2f} {1e3 * r['J_s']:8.1f} "
                  f"{1e3 * r['JG_s']:8.1f} {1e3 * r['numpy_J_s']:8.1f} {1e3 * fl:9.1f} "
                  f"{r['J_s'] / fl:6.1f} {r['JG_s'] / fl:7.1f} {r['numpy_J_s'] / fl:6.1f} "
                  f"{r['peak_rss_MB']:7.0f}")


if __name__ == "__main__":
    main()
