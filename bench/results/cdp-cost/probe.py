"""Is the cart double pendulum's cost geometry what keeps its seed-0 run on the plateau?

    python bench/results/cdp-cost/probe.py TRIAL C STARTS

Replays trial TRIAL's policy search of the committed `reference-gpramp` seed-0 run (same data,
GP and start policy, the run's budget) with the cost's geometry lengths c1 = c2 = C (1 as
shipped, 0.6 the links' own; scenarios.md), then runs the policy found on the true plant from
STARTS start states and scores the rollouts with the shipped cost and success rule.
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np

from aepilco_sym.policy.make import make_policy
from aepilco_sym.runs.evaluate import evaluate_policy
from aepilco_sym.runs.folder import read_run
from aepilco_sym.runs.replay import replay_trial

RUN = "paper_repro/runs/reference-gpramp/cart_double_pendulum/pilco/seed0"


def main() -> None:
    trial, c, starts = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
    saved = read_run(RUN)
    shipped = saved.load_problem()
    C = np.array(shipped.cost_C)  # rows: d_x and d_y of the tip; columns 6-9: s1 c1 s2 c2
    C[0, 6] = C[0, 8] = -c
    C[1, 7] = C[1, 9] = c
    rp = replay_trial(RUN, trial, problem=dataclasses.replace(shipped, cost_C=C))
    t = time.process_time()
    res = rp.search()
    print(f"c = {c}: J {res.J0:.3f} -> {res.J:.3f} in {res.n_eval} evaluations, "
          f"{time.process_time() - t:.0f} s CPU, {res.status}", flush=True)
    pol = make_policy(shipped, saved.config.policy, saved.config.n_centres)
    ev = evaluate_policy(shipped, pol, res.theta, saved.config.success_rule(), n_starts=starts)
    total = ev.real_cost.sum(axis=1)
    print(f"c = {c}: shipped cost over {starts} starts: median sum {np.median(total):.1f}, "
          f"lowest {total.min():.1f}; lowest step cost {ev.real_cost.min():.3f}; "
          f"solved {int(ev.success.sum())} of {starts}")


if __name__ == "__main__":
    main()
