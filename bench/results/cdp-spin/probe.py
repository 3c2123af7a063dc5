"""Does forbidding the spin move the cart double pendulum's search off its plateau?

    python bench/results/cdp-spin/probe.py RUN TRIAL LO HI STARTS

The plateau policies of the committed cart double pendulum runs turn the first link by 7-9
rad, more than a full turn; the solved ones by about pi (a swing to upright). This replays
trial TRIAL of the committed run RUN (same data, GP and start policy; runs.replay) with a
chance constraint th1 in [LO, HI] declared on the system (a run without constraints of its
own takes the system's: the penalty search, with the run's per-step risk and weight), and
prints what the search reaches: J + rho P, the plain J (the run's objective) and the
predicted margin at its policy. Then the recorded policy and the
constrained search's run on the true plant from the same STARTS start states, scored with
the shipped cost and success rule, with the number of rollouts whose th1 leaves [LO, HI].
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

import numpy as np

from aepilco_sym.policy.make import make_policy
from aepilco_sym.runs.evaluate import evaluate_policy
from aepilco_sym.runs.folder import read_run
from aepilco_sym.runs.replay import replay_trial


def main() -> None:
    run, trial = sys.argv[1], int(sys.argv[2])
    lo, hi, starts = float(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
    saved = read_run(run)
    cfg = saved.config
    problem = saved.load_problem()
    rp = replay_trial(run, trial)
    rec, base = rp.record, rp.objective
    con = replay_trial(run, trial, problem=replace(problem, constraints=(("th1", lo, hi),)))
    obj, risk, rho = con.objective, cfg.risk, cfg.penalty_weight
    t = time.process_time()
    res = con.search()
    margin = float(np.min(obj.constraint_values(res.theta)["margin"]))
    print(f"trial {trial}: recorded J {rec.J0:.4f} -> {rec.J:.4f}; with th1 in [{lo}, {hi}] "
          f"(risk {risk}, rho {rho}): J + rho P {res.J0:.4f} -> {res.J:.4f}, plain J at its "
          f"policy {base.value(res.theta):.4f}, worst predicted margin {margin:.3f} rad; "
          f"{res.n_eval} evaluations, {time.process_time() - t:.0f} s CPU, {res.status}",
          flush=True)
    pol = make_policy(problem, cfg.policy, cfg.n_centres)
    rule = cfg.success_rule()
    for name, theta in (("recorded", rec.theta), ("constrained", res.theta)):
        ev = evaluate_policy(problem, pol, theta, rule, n_starts=starts,
                             constraints=obj.constraints)
        total = ev.real_cost.sum(axis=1)
        print(f"{name}: real cost over {starts} starts: median sum {np.median(total):.1f} "
              f"[{np.percentile(total, 25):.1f}, {np.percentile(total, 75):.1f}], lowest "
              f"{total.min():.1f}; solved {int(ev.success.sum())} of {starts}; th1 left "
              f"[{lo}, {hi}] in {ev.n_outside} of {starts}", flush=True)


if __name__ == "__main__":
    main()
