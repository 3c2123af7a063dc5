"""Demo of the symbolic core on the cart pole (the learning loop and CLI come with issue 3).

python -m aepilco_sym [--iters K] [--alpha A] [--seed S]

One random rollout on the true plant -> GP fit -> the objective J(theta) built as a CasADi
graph -> L-BFGS-B on its exact gradient -> the optimised policy run on the true plant.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from . import make_objective
from .optimize import optimize_policy
from .plant import random_policy, simulate
from .problems import get_problem


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m aepilco_sym", description=__doc__.split("\n")[0])
    ap.add_argument("--iters", type=int, default=40, help="L-BFGS-B iterations (default 40)")
    ap.add_argument("--alpha", type=float, default=0.0, help="exploration weight (default 0)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    if a.iters < 1 or not np.isfinite(a.alpha):
        ap.error("--iters must be >= 1 and --alpha finite")
    p = get_problem("cartpole")
    rng = np.random.default_rng(a.seed)
    x0 = rng.multivariate_normal(p.m0, p.S0)
    r = simulate(p, x0, random_policy(p, rng), p.horizon, rng)
    X, Y = p.gp_inputs(r.x_obs[:-1], r.u), np.diff(r.x_obs, axis=0)
    t = time.perf_counter()
    obj = make_objective(p, X, Y, alpha=a.alpha, seed=a.seed)
    print(f"GP on {len(X)} points + objective graph: {time.perf_counter() - t:.2f} s "
          f"({obj.n_params} policy parameters, H = {obj.H})")
    t = time.perf_counter()
    res = optimize_policy(obj, obj.initial_params(), max_iter=a.iters,
                          callback=lambda k, J, best: print(f"\r  eval {k:4d}  best J {best:8.4f}",
                                                            end="", flush=True))
    print(f"\npolicy optimisation: {time.perf_counter() - t:.1f} s, J {res.J0:.3f} -> {res.J:.3f}"
          f" ({res.n_eval} evaluations; {res.status})")
    def act(x_obs, _t):
        return obj.policy.evaluate(res.theta, p.augment(x_obs)[list(p.policy_idx)])[0]

    real = simulate(p, rng.multivariate_normal(p.m0, p.S0), act, p.horizon, rng)
    pred = obj.breakdown(res.theta)["Ec"]
    print(f"predicted sum E[c] = {pred.sum():.2f}, real sum c = {real.cost[1:].sum():.2f} "
          f"over {p.horizon} steps (one trial of learning from one random rollout)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
