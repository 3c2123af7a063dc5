"""Does a wider second cost width carry a plateau search off the plateau?

    python bench/results/cost-widths/widths_replay.py RUN:TRIAL ... [--widths 0.5,2] [--starts 20]

For each trial of a saved run, its policy search is repeated from the same start on the
same GP (runs.replay) with the problem's cost widths and with each ``--widths`` set (the
saturating cost averaged over the widths, blocks/cost.py). Every resulting policy is then
scored on the run's own cost: the predicted J (sum_t E[c_t], H steps) and the plant's summed
cost and share of successes from ``--starts`` start states (runs.evaluate_policy).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from aepilco_sym.runs.evaluate import evaluate_policy
from aepilco_sym.runs.folder import read_run
from aepilco_sym.runs.replay import replay_trial


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trials", nargs="+", metavar="RUN:TRIAL")
    ap.add_argument("--widths", nargs="+", default=["0.5,2"])
    ap.add_argument("--starts", type=int, default=20)
    ap.add_argument("--max-iter", type=int, default=None)
    a = ap.parse_args()
    for item in a.trials:
        run, k = item.rsplit(":", 1)
        own = read_run(run).load_problem()
        base = replay_trial(run, int(k), problem=own)
        cfg, rule = base.config, base.config.success_rule()
        print(f"{run} trial {k}: start J {base.objective.value(base.start):.3f}, recorded J "
              f"{base.record.J:.3f} (widths {own.cost_widths})", flush=True)
        kw = {} if a.max_iter is None else {"max_iter": a.max_iter}
        for text in ["own", *a.widths]:
            t = time.perf_counter()
            if text == "own":
                rp = base
            else:
                w = tuple(float(v) for v in text.split(","))
                rp = replay_trial(run, int(k), problem=replace(own, cost_widths=w))
            res = rp.search(**kw)
            J_own = base.objective.value(res.theta)
            ev = evaluate_policy(own, base.objective.policy, res.theta, rule,
                                 n_starts=a.starts, seed=cfg.seed)
            print(f"    widths {text}: its J {res.J:.3f} after {res.n_iter} iterations, "
                  f"{time.perf_counter() - t:.0f} s; own-cost J {J_own:.3f}; plant: own cost "
                  f"{np.mean(ev.real_cost.sum(axis=1)):.2f} per rollout, successes "
                  f"{ev.success_rate:.2f}", flush=True)


if __name__ == "__main__":
    main()
