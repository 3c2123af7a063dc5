"""Milliseconds of one FITC term (gp/fitc.py _fitc_core) at the pendubot's size (N = 2400,
M = 300, D = 7) on one thread, best and median of 15; saves its value and gradients to
OUT.npy, so two trees can be compared bit for bit.

    OPENBLAS_NUM_THREADS=1 [PYTHONPATH=TREE] python bench/results/gp-training/fitc_term.py OUT.npy
"""

import sys
import time

import numpy as np
from threadpoolctl import threadpool_limits

from aepilco_sym.gp import fitc


def main(out: str) -> None:
    threadpool_limits(1)
    rng = np.random.default_rng(0)
    N, M, D = 2400, 300, 7
    X = rng.standard_normal((N, D)) * 2
    y = np.sin(X @ rng.standard_normal(D)) + 0.05 * rng.standard_normal(N)
    Xu = X[rng.choice(N, M, replace=False)]
    hyp = np.concatenate([np.log(np.full(D, 1.5)), [0.0, np.log(0.05)]])
    val, g, gXu = fitc._fitc_core(hyp, Xu, X, y, 1e-6)
    ts = []
    for _ in range(15):
        t = time.perf_counter()
        fitc._fitc_core(hyp, Xu, X, y, 1e-6)
        ts.append(time.perf_counter() - t)
    print(f"_fitc_core: best {min(ts) * 1e3:.1f} ms, median {np.median(ts) * 1e3:.1f} ms")
    np.save(out, np.concatenate([[val], g, gXu.ravel()]))


if __name__ == "__main__":
    main(sys.argv[1])
