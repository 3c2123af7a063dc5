"""Replay a stuck trial: PILCO's search against the same search on J plus the
information-gain term (alpha 'auto' at fraction F), from the same warm start and GP; each
policy kept then runs 20 times on the true plant.

Usage (repository root):  python bench/results/stuck-rule/replay_explore.py RUN K F [F ...]

Prints J before and after each search, the cost part and the information gain of the
exploring policies, and for each policy the mean real cost of its 20 rollouts and the lowest
single-step cost any of them reached (1: never near the target; 0: at it).
"""

import sys
import time

import numpy as np

from aepilco_sym.learning.auto_alpha import auto_alpha
from aepilco_sym.learning.optimizer import optimize_policy
from aepilco_sym.objective.numeric import make_objective
from aepilco_sym.plant import simulate
from aepilco_sym.policy.make import actions
from aepilco_sym.runs.folder import read_run
from aepilco_sym.runs.replay import replay_trial


def main() -> None:
    run, k, fracs = sys.argv[1], int(sys.argv[2]), [float(a) for a in sys.argv[3:]]
    rp = replay_trial(run, k)
    cfg = rp.config
    p = read_run(run).load_problem()
    gp = rp.objective.gp  # trial k's GP, rebuilt from the run folder by replay_trial

    def real(policy, th, n=20):
        rng = np.random.default_rng(7)
        costs, low = [], []
        for _ in range(n):
            x0 = rng.multivariate_normal(p.m0, p.S0)
            r = simulate(p, x0, lambda x, t: actions(p, policy, th, x)[0], p.horizon, rng)
            costs.append(r.cost[1:].sum())
            low.append(r.cost[1:].min())
        return f"real mean cost {np.mean(costs):.2f}, lowest step cost {np.min(low):.3f}"

    t = time.perf_counter()
    r0 = rp.search()
    print(f"trial {k} N={rp.record.n_train}: pilco warm {r0.J0:.2f}->{r0.J:.2f} "
          f"({time.perf_counter() - t:.0f}s); {real(rp.objective.policy, r0.theta)}",
          flush=True)
    for f in fracs:
        obj = make_objective(p, None, None, gp=gp, alpha=0.0, seed=cfg.seed,
                             backend=cfg.backend, policy=rp.objective.policy,
                             exploration="info-gain", noisy_input=cfg.noisy_input)
        a = auto_alpha(obj.breakdown(rp.start), "info-gain", f, 0)
        obj = obj.with_alpha(a)
        r = optimize_policy(obj, rp.start, method=cfg.optimizer, max_iter=cfg.search_budget(k))
        parts = obj.breakdown(r.theta)
        print(f"  info-gain f={f} alpha={a:.3g}: J {r.J0:.2f}->{r.J:.2f}, cost part "
              f"{float(parts['cost']):.2f}, info {float(parts['info'].sum()):.2f}; "
              f"{real(obj.policy, r.theta)}", flush=True)


if __name__ == "__main__":
    main()
