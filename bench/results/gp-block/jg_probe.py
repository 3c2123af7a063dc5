"""J + gradient at the start policy and the exp floor (profile-2026-12-21.md).

    REP=10 AEPILCO_THREADS=2 python bench/results/gp-block/jg_probe.py SYSTEM N [SECONDS]

A full GP on N random-rollout transitions of SYSTEM (fitted once, kept in the temp folder),
the system's horizon and centres; prints the best of REP J + gradient times and of numpy's
exp floor, timed in turn (timing.best_times), and their ratio. SECONDS: then evaluate J +
gradient in a loop that long (a target for ``perf record -p PID``).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # bench/
from rollout_data import random_data  # noqa: E402

import aepilco_sym as ae  # noqa: E402
from aepilco_sym.gp import GaussianProcess  # noqa: E402
from aepilco_sym.gp.model import fit_gp  # noqa: E402
from aepilco_sym.problems import get_problem  # noqa: E402

from timing import best_times  # noqa: E402


def main():
    threadpool_limits(1)
    system = sys.argv[1] if len(sys.argv) > 1 else "cartpole"
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 300
    path = Path(tempfile.gettempdir()) / f"jg_probe_gp_{system}_{n}.npz"
    p = get_problem(system)
    if not path.exists():
        X, Y = random_data(p, n, np.random.default_rng(0))
        gp = fit_gp(X, Y, seed=0, n_inducing=max(n, p.n_inducing))  # a full GP at any n
        np.savez(path, X=gp.X, beta=gp.beta, iK=gp.iK, hyp=gp.hyp)
    d = np.load(path)
    gp = GaussianProcess(d["X"], d["beta"], d["iK"], d["hyp"])
    obj = ae.make_objective(p, None, None, gp=gp)
    theta = obj.initial_params()
    buf = np.random.default_rng(1).standard_normal(gp.E * (gp.E + 1) // 2 * gp.N ** 2)
    out = np.empty_like(buf)
    t = best_times({"floor": lambda: np.exp(buf, out=out),
                    "jg": lambda: obj.value_and_grad(theta)}, int(os.environ.get("REP", 10)))
    floor, jg = obj.H * t["floor"], t["jg"]
    print(f"threads {os.environ.get('AEPILCO_THREADS')} JG {1e3 * jg:.1f} ms floor "
          f"{1e3 * floor:.1f} ms ratio {jg / floor:.2f}")
    if len(sys.argv) > 3:
        t = time.time()
        while time.time() - t < float(sys.argv[3]):
            obj.value_and_grad(theta)


if __name__ == "__main__":
    main()
