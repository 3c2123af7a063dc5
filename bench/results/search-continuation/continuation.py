"""Cost-width continuation on the shared cart-pole instance (README beside this file).

Usage:  python bench/results/search-continuation/continuation.py W1:K1,...,0.25:KN STARTS
                                                                   [METHOD] [--instance PATH]

Stage i runs METHOD (default bfgs-wp) for K_i line searches on the same model with the
saturating cost of width W_i, from the previous stage's point; the last stage should be the
true width 0.25. Starts: the shared start and STARTS - 1 perturbations of it by 1e-6
(relative), drawn as bench/bench_policy_search.py draws them. Prints the true J per start.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

import aepilco_sym as ae
from aepilco_sym.learning import optimize_policy
from aepilco_sym.problems import CARTPOLE

ap = argparse.ArgumentParser()
ap.add_argument("stages", help="W:K,W:K,... (cost width : line searches)")
ap.add_argument("starts", type=int)
ap.add_argument("method", nargs="?", default="bfgs-wp")
ap.add_argument("--instance", type=Path, default=Path(__file__).resolve().parents[4] / "shared"
                / "bench" / "cartpole-policy-search.npz")
a = ap.parse_args()
stages = [(float(w), int(k)) for w, k in (s.split(":") for s in a.stages.split(","))]

d = np.load(a.instance)


def objective(width: float):
    p = dataclasses.replace(CARTPOLE, cost_widths=(width,))
    return ae.make_objective(p, d["X"], d["Y"], log_hyp=d["log_hyp"], n_centres=10)


true = objective(0.25)
by_width = {w: objective(w) for w, _ in stages}
theta0 = true.rbf_params(d["centres"], d["targets"], d["log_lengthscales"])
rng = np.random.default_rng(0)
starts = [theta0] + [theta0 * (1 + 1e-6 * rng.standard_normal(theta0.shape))
                     for _ in range(a.starts - 1)]
for o in by_width.values():
    o.value_and_grad(theta0)  # build and warm up
Js, secs, evals = [], [], []
for th in starts:
    t, n, trace = time.perf_counter(), 0, []
    for w, k in stages:
        r = optimize_policy(by_width[w], th, method=a.method, max_iter=k)
        th, n = r.theta, n + r.n_eval
        trace.append(f"w {w}: J_w {r.J:.2f}, J {true.value(th):.2f}")
    secs.append(time.perf_counter() - t)
    Js.append(true.value(th))
    evals.append(n)
    print(f"  J = {Js[-1]:.3f}  ({'; '.join(trace)})  {n} evaluations, {secs[-1]:.1f} s",
          flush=True)
Js = np.array(Js)
print(f"{a.stages} {a.method}: median J {np.median(Js):.3f}, left the plateau "
      f"{int(np.sum(Js < 20))}/{len(Js)}, median {np.median(evals):.0f} evaluations, "
      f"{np.median(secs):.1f} s per search; " + " ".join(f"{j:.2f}" for j in Js))
