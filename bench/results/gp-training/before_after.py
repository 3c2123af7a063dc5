"""GP training of two library versions on identical data, for one-run before/after figures.

Usage (from the repository root; each run imports the tree on PYTHONPATH):
    python bench/results/gp-training/before_after.py make pendubot 2400 60 /tmp/pb.npz
    PYTHONPATH=OLD_TREE python bench/results/gp-training/before_after.py fit /tmp/pb.npz LABEL
    python bench/results/gp-training/before_after.py fit /tmp/pb.npz LABEL [--rule W:RTOL]

``make``: random-rollout data of the system (bench/rollout_data.py, seed 0), n + add training
and 600 held-out transitions. ``fit``: a cold FITC fit on the first n points (100 iterations,
the learner's cap), then a warm refit on all n + add from it; prints seconds and the held-out
log density per output. Thread settings come from the environment (the old tree used BLAS's
own default, two threads here, unless OPENBLAS_NUM_THREADS is set).
"""

import os
import sys
import time
from pathlib import Path

import numpy as np


def make(system, n, add, out):
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from rollout_data import random_data

    from aepilco_sym.problems import get_problem
    p = get_problem(system)
    rng = np.random.default_rng(0)
    X, Y = random_data(p, int(n) + int(add), rng)
    Xt, Yt = random_data(p, 600, rng)
    np.savez(out, X=X, Y=Y, Xt=Xt, Yt=Yt, n=int(n), M=p.n_inducing)


def fit(data, label, rule=None):
    import aepilco_sym
    from aepilco_sym.gp.model import fit_gp
    from aepilco_sym.gp.predict import predict
    from aepilco_sym.gp.settings import GPTrainSettings
    d = np.load(data)
    X, Y, Xt, Yt, n, M = d["X"], d["Y"], d["Xt"], d["Yt"], int(d["n"]), int(d["M"])
    kw = {} if rule is None else {"stop_window": int(rule.split(":")[0]),
                                  "stop_rtol": float(rule.split(":")[1])}
    s = GPTrainSettings(max_iter=100, **kw)

    def density(gp):
        mu, var = predict(gp.X, gp.beta, gp.iK, gp.hyp, Xt)
        var = var + np.exp(2 * gp.hyp[-1])
        return np.mean(-0.5 * (np.log(2 * np.pi * var) + (Yt - mu) ** 2 / var), axis=0)

    t = time.perf_counter()
    cold = fit_gp(X[:n], Y[:n], seed=0, n_inducing=M, settings=s)
    t_cold = time.perf_counter() - t
    t = time.perf_counter()
    warm = fit_gp(X, Y, seed=1, hyp0=cold.hyp, n_inducing=M, settings=s, Xu0=cold.X)
    t_warm = time.perf_counter() - t
    where = os.path.dirname(aepilco_sym.__file__)
    for what, gp, sec in (("cold", cold, t_cold), ("warm", warm, t_warm)):
        v = density(gp)
        print(f"{label:>24} {what} {sec:7.1f} s   held-out " + " ".join(f"{x:7.3f}" for x in v)
              + f"   mean {v.mean():.3f}   [{where}, OPENBLAS_NUM_THREADS="
              f"{os.environ.get('OPENBLAS_NUM_THREADS')}]", flush=True)


if __name__ == "__main__":
    if sys.argv[1] == "make":
        make(*sys.argv[2:6])
    else:
        fit(sys.argv[2], sys.argv[3], sys.argv[5] if sys.argv[4:5] == ["--rule"] else None)
