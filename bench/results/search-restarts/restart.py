"""Perturbed restarts on the plateau, shared instance. Usage:
python restart.py PRESET BUDGET WINDOW RTOL SIGMA [STARTS]
Each segment: bfgs_wolfe(PRESET) with Stall(WINDOW, RTOL) until stall or budget; then restart
from best * (1 + SIGMA * xi) (relative, seeded), fresh H. Total line searches <= BUDGET."""
import os, sys, time
import numpy as np
from threadpoolctl import threadpool_limits
import aepilco_sym as ae
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.learning.bfgs import PRESETS, bfgs_wolfe
from aepilco_sym.learning.stall import Stall
from aepilco_sym.util.tracker import BestTracker
threadpool_limits(1)
preset, budget, window, rtol, sigma = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
nstarts = int(sys.argv[6]) if len(sys.argv) > 6 else 11
mode = os.environ.get("MODE", "rel")
d = np.load("/work/shared/bench/cartpole-policy-search.npz")
obj = ae.make_objective(CARTPOLE, d["X"], d["Y"], log_hyp=d["log_hyp"], n_centres=10)
theta0 = obj.rbf_params(d["centres"], d["targets"], d["log_lengthscales"])
rng = np.random.default_rng(0)
starts = [theta0] + [theta0 * (1 + 1e-6 * rng.standard_normal(theta0.shape)) for _ in range(nstarts - 1)]
obj.value_and_grad(theta0)
Js, secs, evs = [], [], []
for k, th in enumerate(starts):
    t = time.perf_counter()
    tr = BestTracker(obj.value_and_grad)
    prng = np.random.default_rng(1000 + k)
    left, x, segs = budget, th, []
    while left > 0:
        rule = Stall(window, rtol) if window > 0 else None
        _, f, nit, status = bfgs_wolfe(tr, x, left, PRESETS[preset], stop=rule)
        segs.append(f"{nit}:{tr.best_value:.2f}")
        left -= max(nit, 1)
        if left <= 0 or window <= 0:
            break
        xb = tr.best_x
        if mode == "rel":
            x = xb * (1 + sigma * prng.standard_normal(xb.shape))
        else:
            x = xb + sigma * prng.standard_normal(xb.shape)
    secs.append(time.perf_counter() - t); Js.append(tr.best_value); evs.append(len(tr.history))
    print(f"start {k}: J {tr.best_value:.3f} evals {len(tr.history)} {secs[-1]:.1f} s  segs {' '.join(segs)}", flush=True)
Js = np.array(Js)
print(f"{preset} budget {budget} stall {window}:{rtol} sigma {sigma} {mode}: median {np.median(Js):.3f}, left {int((Js<20).sum())}/{len(Js)}, evals {int(np.median(evs))}, {np.median(secs):.1f} s")
