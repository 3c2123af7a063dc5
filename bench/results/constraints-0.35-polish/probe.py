"""Replay constrained trials' policy searches with IPOPT's polish off (as they ran) and on.

    python bench/results/constraints-0.35-polish/probe.py DIR:TRIAL [DIR:TRIAL ...]

For each trial: the penalty search's point (J, smallest scaled margin), the polished point,
and the J and feasibility each search returns (learning/constrained.py). One BLAS thread.
"""
import sys
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

from aepilco_sym.learning import constrained as C
from aepilco_sym.runs.replay import replay_trial

threadpool_limits(1)
for arg in sys.argv[1:]:
    d, k = arg.rsplit(":", 1)
    t = time.perf_counter()
    rep = replay_trial(Path(d), int(k))
    obj, budget = rep.objective, rep.config.search_budget(int(k))
    ev = C.Evaluations(obj)
    x, _ = C.penalty_start(obj, rep.start, budget)
    y, n = C.polish(obj, x, ev)
    (Jx, gx), (Jy, gy) = ev.values(x), ev.values(y)
    print(f"{d} trial {k}: recorded J {rep.record.J:.3f}; penalty point J {Jx:.3f} margin "
          f"{gx.min():.4f}; polished J {Jy:.3f} margin {gy.min():.4f} ({n} evaluations)")
    for on in (False, True):
        r = rep.search(feasible_polish=on)
        print(f"  polish {'on ' if on else 'off'}: J {r.J:.3f} feasible {r.feasible}")
    print(f"  {time.perf_counter() - t:.0f} s", flush=True)
