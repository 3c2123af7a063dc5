"""Replay trials of a stuck run: the warm start's search against searches from fresh draws of
the initial policy, same objective and budget.

Usage (repository root):  python bench/results/stuck-rule/replay_fresh.py RUN K1,K2,... NF

RUN is a run folder with its .npz files (the pendubot's reference-noisy seed 3 here: they
stay on the machine that ran it); NF fresh draws (default_rng([100 + j, k])) per trial.
"""

import sys
import time

import numpy as np

from aepilco_sym.learning.optimizer import optimize_policy
from aepilco_sym.runs.folder import read_run
from aepilco_sym.runs.replay import replay_trial


def main() -> None:
    run, trials, nf = sys.argv[1], [int(a) for a in sys.argv[2].split(",")], int(sys.argv[3])
    p = read_run(run).load_problem()
    for k in trials:
        rp = replay_trial(run, k)
        cfg = rp.config
        t = time.perf_counter()
        r0 = rp.search()
        row = (f"trial {k}: recorded J {rp.record.J:.3f}; warm {r0.J0:.3f}->{r0.J:.3f} "
               f"({time.perf_counter() - t:.0f}s)")
        for j in range(nf):
            th = rp.objective.policy.initial_params(p, np.random.default_rng([100 + j, k]))
            r = optimize_policy(rp.objective, th, method=cfg.optimizer,
                                max_iter=cfg.search_budget(k), stall=cfg.stall())
            row += f" | fresh{j} {r.J0:.2f}->{r.J:.2f}"
        print(row, flush=True)


if __name__ == "__main__":
    main()
