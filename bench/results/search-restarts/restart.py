"""Perturbed restarts on the plateau, shared instance (README.md beside this file).

Usage:  python bench/results/search-restarts/restart.py PRESET BUDGET WINDOW RTOL SIGMA [STARTS]

Each segment is bfgs_wolfe(PRESET) with Stall(WINDOW, RTOL) until it stalls or the budget is
spent; the next starts from best * (1 + SIGMA xi) (relative, seeded per start) with a fresh
inverse Hessian. BUDGET line searches in all; the starts are bench_policy_search.py's.
"""

import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

import aepilco_sym as ae
from aepilco_sym.learning.bfgs import PRESETS, bfgs_wolfe
from aepilco_sym.learning.stall import Stall
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.util.tracker import BestTracker

INSTANCE = Path(__file__).resolve().parents[4] / "shared" / "bench" / "cartpole-policy-search.npz"

threadpool_limits(1)
preset, budget, window = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
rtol, sigma = float(sys.argv[4]), float(sys.argv[5])
n_starts = int(sys.argv[6]) if len(sys.argv) > 6 else 11
d = np.load(INSTANCE)
obj = ae.make_objective(CARTPOLE, d["X"], d["Y"], log_hyp=d["log_hyp"], n_centres=10)
theta0 = obj.rbf_params(d["centres"], d["targets"], d["log_lengthscales"])
rng = np.random.default_rng(0)
starts = [theta0] + [theta0 * (1 + 1e-6 * rng.standard_normal(theta0.shape))
                     for _ in range(n_starts - 1)]
obj.value_and_grad(theta0)
Js, secs, evs = [], [], []
for k, th in enumerate(starts):
    t = time.perf_counter()
    tr = BestTracker(obj.value_and_grad)
    prng = np.random.default_rng(1000 + k)
    left, x, segs = budget, th, []
    while left > 0:
        _, f, nit, status = bfgs_wolfe(tr, x, left, PRESETS[preset], stop=Stall(window, rtol))
        segs.append(f"{nit}:{tr.best_value:.2f}")
        left -= max(nit, 1)
        x = tr.best_x * (1 + sigma * prng.standard_normal(tr.best_x.shape))
    secs.append(time.perf_counter() - t)
    Js.append(tr.best_value)
    evs.append(len(tr.history))
    print(f"start {k}: J {Js[-1]:.3f} evals {evs[-1]} {secs[-1]:.1f} s  segs {' '.join(segs)}",
          flush=True)
Js = np.array(Js)
print(f"{preset} budget {budget} stall {window}:{rtol} sigma {sigma} rel: median "
      f"{np.median(Js):.3f}, left {int((Js < 20).sum())}/{len(Js)}, evals "
      f"{int(np.median(evs))}, {np.median(secs):.1f} s")
