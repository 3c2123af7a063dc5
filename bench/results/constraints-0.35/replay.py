"""Repeat one trial's policy search of a saved (constrained) run with other searches.

Usage:  python bench/results/constraints-0.35/replay.py RUN_FOLDER TRIAL METHOD [METHOD ...]

E.g. the penalty run's first solved trial with IPOPT (README, "What it shows"):
    python bench/results/constraints-0.35/replay.py bench/results/constraints/bfgs-wp-seed0 5 ipopt
Needs the folder's .npz files (they stay on the machine that ran it).
"""

from __future__ import annotations

import sys
import time

from aepilco_sym.runs import replay_trial

run, k, methods = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
rp = replay_trial(run, k)
print(f"recorded: J {rp.record.J:.3f}, status {rp.record.opt_status}", flush=True)
for method in methods:
    t = time.perf_counter()
    r = rp.search(method=method)
    print(f"  {method}: J {r.J:.3f}, keeps every predicted bound {r.feasible} (smallest "
          f"scaled margin {r.min_margin:.4f}), {r.status}, {r.n_eval} evaluations, "
          f"{time.perf_counter() - t:.0f} s", flush=True)
