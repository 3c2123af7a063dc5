"""Is the cart double pendulum's plateau a budget limit of the policy search?

    python bench/results/cdp-budget/probe.py RUN TRIAL BUDGET STARTS

Replays trial TRIAL's first policy search of the committed run RUN (same data, GP and start
policy; runs.replay) with BUDGET line searches instead of the run's 150. The BFGS search is
deterministic, so its first part is the recorded search: the probe prints where the longer
search first reaches the recorded J (a stuck trial's recorded evaluations count its
fresh-start search too), then the best J as it goes on. Both policies (the recorded one and
the longer search's) then run on the true plant from the same STARTS start states, scored
with the shipped cost and success rule.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from aepilco_sym.policy.make import make_policy
from aepilco_sym.runs.evaluate import evaluate_policy
from aepilco_sym.runs.folder import read_run
from aepilco_sym.runs.replay import replay_trial


def main() -> None:
    run, trial, budget, starts = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    saved = read_run(run)
    rp = replay_trial(run, trial)
    rec = rp.record
    t = time.process_time()
    res = rp.search(max_iter=budget)
    best = np.minimum.accumulate(np.asarray(res.history, float))
    reached = np.flatnonzero(best <= rec.J)
    k = int(reached[0]) + 1 if reached.size else len(best)
    print(f"trial {trial}: recorded J {rec.J0:.6f} -> {rec.J:.6f} ({rec.opt_evals} evaluations "
          f"in all); the replay starts at {res.J0:.6f}, reaches {best[k - 1]:.6f} at "
          f"evaluation {k}")
    marks = sorted({m for m in (k, 2 * k, 3 * k, 4 * k, 6 * k, 8 * k) if m < len(best)})
    print("best J after evaluations: " + ", ".join(f"{m}: {best[m - 1]:.4f}" for m in marks)
          + f"; end {res.J:.4f} after {res.n_eval} evaluations, {res.n_iter} line searches, "
          f"{time.process_time() - t:.0f} s CPU, {res.status}", flush=True)
    problem = saved.load_problem()
    pol = make_policy(problem, saved.config.policy, saved.config.n_centres)
    rule = saved.config.success_rule()
    for name, theta in (("recorded", rec.theta), (f"{budget} line searches", res.theta)):
        ev = evaluate_policy(problem, pol, theta, rule, n_starts=starts)
        total = ev.real_cost.sum(axis=1)
        print(f"{name}: real cost over {starts} starts: median sum {np.median(total):.1f} "
              f"[{np.percentile(total, 25):.1f}, {np.percentile(total, 75):.1f}], lowest "
              f"{total.min():.1f}; solved {int(ev.success.sum())} of {starts}", flush=True)


if __name__ == "__main__":
    main()
