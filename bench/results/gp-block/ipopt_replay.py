"""One recorded IPOPT trial's policy search, replayed and timed (bench/results/gp-block/README.md).

    python bench/results/gp-block/ipopt_replay.py RUN_FOLDER TRIAL

Prints the search's seconds, evaluations, final J, its worst predicted margin and whether
it kept every bound, with the library the interpreter imports (a worktree on PYTHONPATH
for the tree before), so two trees can be run in turn on the same recorded trial.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

import aepilco_sym
from aepilco_sym.runs import replay_trial


def main():
    folder, trial = Path(sys.argv[1]), int(sys.argv[2])
    threadpool_limits(1)
    rp = replay_trial(folder, trial)
    rp.objective.constraint_derivs(rp.start)  # build the Functions before the clock
    t = time.perf_counter()
    res = rp.search()
    sec = time.perf_counter() - t
    print(f"{Path(aepilco_sym.__file__).parents[1]}: {folder.name} trial {trial}: {sec:.1f} s, "
          f"{res.n_eval} evaluations, {res.n_iter} iterations, J {res.J:.9f}, "
          f"min margin {res.min_margin:.3e}, feasible {res.feasible}, status {res.status}")


if __name__ == "__main__":
    main()
