"""Searches from fresh random start policies on the shared instance (README.md beside this).

Usage:  python bench/results/search-restarts/randstarts.py K BUDGET METHOD

K start policies drawn as the learner draws its first (policy.initial_params, seeds 100..),
each searched with METHOD for BUDGET line searches.
"""

import sys
import time
from pathlib import Path

import numpy as np

import aepilco_sym as ae
from aepilco_sym.learning import optimize_policy
from aepilco_sym.problems import CARTPOLE

INSTANCE = Path(__file__).resolve().parents[4] / "shared" / "bench" / "cartpole-policy-search.npz"

K, budget, method = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
d = np.load(INSTANCE)
obj = ae.make_objective(CARTPOLE, d["X"], d["Y"], log_hyp=d["log_hyp"], n_centres=10)
obj.value_and_grad(obj.rbf_params(d["centres"], d["targets"], d["log_lengthscales"]))
Js = []
for k in range(K):
    th = obj.policy.initial_params(CARTPOLE, np.random.default_rng(100 + k))
    t = time.perf_counter()
    r = optimize_policy(obj, th, method=method, max_iter=budget)
    h = np.minimum.accumulate(r.history)
    at = [h[min(n, len(h)) - 1] for n in (25, 50, 100)]
    print(f"rand {k}: J0 {r.J0:.2f} -> {r.J:.3f} evals {r.n_eval} "
          f"{time.perf_counter() - t:.1f} s; best after 25/50/100 evals: "
          + " ".join(f"{v:.2f}" for v in at), flush=True)
    Js.append(r.J)
print("median", np.median(Js), "left", sum(j < 20 for j in Js), "/", K)
