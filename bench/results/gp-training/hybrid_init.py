"""Could FITC's first fits be skipped? Full-GP hyperparameters + a FITC predictor on chosen
inducing inputs, against FITC's joint training, on the same random-rollout data.

Usage (repository root):  python bench/results/gp-training/hybrid_init.py SYSTEM N [N ...]

For each N it prints the wall time and the held-out mean log predictive density (600 points
of other random rollouts, averaged over the outputs) of
  full     the full GP trained on all N points (gp/full.py, 300 iterations at most),
  random   FITC at the full GP's hyperparameters, inducing inputs a random subset of X,
  kmeans   the same with k-means centres of X scaled by the mean length-scales (scipy),
  fitc     today's FITC training (joint in hyp and Xu, 100 iterations, cold).
"hybrid +s" is the time on top of the full GP's. One BLAS thread, one training thread.
"""

import os
import sys
import time
from pathlib import Path

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # bench/: rollout_data

import numpy as np  # noqa: E402
from rollout_data import held_out_log_density, random_data  # noqa: E402
from scipy.cluster.vq import kmeans2  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from aepilco_sym.gp import GPTrainSettings  # noqa: E402
from aepilco_sym.gp.full import train_full  # noqa: E402
from aepilco_sym.gp.model import fit_gp, fitc_from_hyp, gp_from_hyp  # noqa: E402
from aepilco_sym.native import set_block_threads  # noqa: E402
from aepilco_sym.problems import get_problem  # noqa: E402


def log_density(gp, X, Y) -> float:
    return float(held_out_log_density(gp, X, Y).mean())


def main() -> None:
    threadpool_limits(1)
    set_block_threads(1)
    system, sizes = sys.argv[1], [int(a) for a in sys.argv[2:]]
    p = get_problem(system)
    rng = np.random.default_rng(0)
    X, Y = random_data(p, max(sizes), rng)
    Xt, Yt = random_data(p, 600, rng)
    M = p.n_inducing
    print(f"{system}: FITC M = {M}; held-out mean log density (higher is better)")
    for N in sizes:
        x, y = X[:N], Y[:N]
        t = time.perf_counter()
        hyp = train_full(x, y, settings=GPTrainSettings(max_iter=300),
                         rng=np.random.default_rng(0))
        t_full = time.perf_counter() - t
        row = f"N = {N:5d}  full {t_full:6.1f} s {log_density(gp_from_hyp(x, y, hyp), Xt, Yt):.3f}"
        if N > M:
            idx = np.sort(np.random.default_rng(1).choice(N, M, replace=False))
            t = time.perf_counter()
            rand = fitc_from_hyp(x, y, x[idx], hyp)
            t_r = time.perf_counter() - t
            sc = np.exp(hyp[:-2]).mean(1)
            t = time.perf_counter()
            cen, _ = kmeans2(x / sc, M, minit="++", seed=1, iter=20)
            km = fitc_from_hyp(x, y, cen * sc, hyp)
            t_k = time.perf_counter() - t
            t = time.perf_counter()
            fitc = fit_gp(x, y, seed=0, n_inducing=M, settings=GPTrainSettings(max_iter=100))
            t_f = time.perf_counter() - t
            row += (f" | random +{t_r:.2f} s {log_density(rand, Xt, Yt):.3f}"
                    f" | kmeans +{t_k:.2f} s {log_density(km, Xt, Yt):.3f}"
                    f" | fitc {t_f:6.1f} s {log_density(fitc, Xt, Yt):.3f}")
        print(row, flush=True)


if __name__ == "__main__":
    main()
