"""The predicted |x| band of every policy of an unconstrained run, each under its own trial's
model, beside the real rollout: how much room a track limit leaves (README, "What is
feasible").

Usage:  python bench/results/constraints-0.35/band.py RUN_FOLDER LAST_TRIAL

Prints, per trial k, max_t |mu_t| + 1.96 sd_t of the cart position predicted for trial k's
policy (the objective replayed from the folder, aepilco_sym.runs.replay_trial) and the real
max |x| of its rollout. Needs the folder's .npz files.
"""

from __future__ import annotations

import sys

import numpy as np

from aepilco_sym.objective.numeric import make_objective
from aepilco_sym.runs import replay_trial

run, last = sys.argv[1], int(sys.argv[2])
for k in range(1, last + 1):
    rp = replay_trial(run, k)
    o = rp.objective
    # a constraint far outside the motion only to get the predicted mean and std of x
    probe = make_objective(o.problem, None, None, gp=o.gp, constraints=(("x", -10.0, 10.0),),
                           risk=0.05)
    saved = np.load(f"{run}/trial_{k:03d}.npz")
    v = probe.constraint_values(saved["theta"])
    mu, sd = np.ravel(v["mu"]), np.ravel(v["sd"])
    x_real = saved["rollout0_x_true"][:, 0]
    print(f"trial {k}: J {rp.record.J:.2f}, predicted band {np.max(np.abs(mu) + 1.96 * sd):.3f} m"
          f", real max |x| {np.max(np.abs(x_real)):.3f} m")
