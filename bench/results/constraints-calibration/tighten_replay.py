"""Does a smaller per-step risk (a larger z) lower the share of rollouts that leave the track?

    python bench/results/constraints-calibration/tighten_replay.py RUN:TRIAL ... [--risks ...]

For each trial of a constrained run (its .npz files needed), the trial's search is run again
from the policy it kept (warm start, as a post-search tightening would), with its objective
at each per-step risk; the resulting policy's share of 1000 rollouts through the trial's GP
leaving the track (learning.gp_monte_carlo, latent f) and of 100 plant rollouts
(runs.evaluate_policy), beside the kept policy's, J and whether every predicted bound holds.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from aepilco_sym.learning import optimize_policy
from aepilco_sym.learning.gp_monte_carlo import gp_rollouts, outside_shares
from aepilco_sym.runs.evaluate import evaluate_policy
from aepilco_sym.runs.replay import replay_trial


def shares(obj, cons, theta, cfg, k):
    p = obj.problem
    xs = gp_rollouts(p, obj.gp, obj.policy, theta, 1000, np.random.default_rng([cfg.seed, k, 7]))
    ev = evaluate_policy(p, obj.policy, theta, cfg.success_rule(), constraints=cons,
                         seed=cfg.seed)
    return outside_shares(cons, p, xs)[1], ev.n_outside / ev.n_starts, ev.success_rate


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trials", nargs="+", metavar="RUN:TRIAL")
    ap.add_argument("--risks", type=float, nargs="+", default=[0.0025, 0.000625])
    a = ap.parse_args()
    for item in a.trials:
        run, k = item.rsplit(":", 1)
        rp = replay_trial(run, int(k))
        cfg, obj, rec = rp.config, rp.objective, rp.record
        cons = cfg.constraint_set(obj.problem)
        q, real, ok = shares(obj, cons, rec.theta, cfg, int(k))
        print(f"{run} trial {k}: kept policy (risk {cfg.risk}): J {rec.J:.3f}; outside: GP MC "
              f"{q:.3f}, plant {real:.2f}; plant successes {ok:.2f}", flush=True)
        for r in a.risks:
            t = time.perf_counter()
            tight = replace(obj, risk=r)
            res = optimize_policy(tight, rec.theta, method=cfg.optimizer,
                                  max_iter=cfg.search_budget(int(k)), stall=cfg.stall(),
                                  feasible_polish=cfg.feasible_polish)
            q, real, ok = shares(tight, cons, res.theta, cfg, int(k))
            print(f"    risk {r:g}: J {res.J:.3f}, feasible {res.feasible}, "
                  f"{time.perf_counter() - t:.0f} s; outside: GP MC {q:.3f}, plant {real:.2f}; "
                  f"plant successes {ok:.2f}", flush=True)


if __name__ == "__main__":
    main()
