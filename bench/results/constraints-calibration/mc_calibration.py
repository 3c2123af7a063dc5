"""Does Monte Carlo through the GP see the real violations that moment matching misses?

    python bench/results/constraints-calibration/mc_calibration.py DIR [DIR ...] [--n 1000]

For every controlled trial of the constrained runs in each DIR (run folders with their .npz
files, e.g. bench/results/constraints-0.35-risk0.01), the trial's own GP (rebuilt from its
saved hyperparameters: runs.replay.trial_gp) and the policy it ran: the share of n rollouts
through the GP (learning.gp_monte_carlo, latent f, and f with the GP's noise) that leave the
track at some step, beside what that trial's real rollout did. Prints a line per trial and
the real violation rate per band of the Monte Carlo share; with a run's eval.json, also the
final policy's starts of 100 leaving the track on the plant beside its Monte Carlo share.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from aepilco_sym.learning.gp_monte_carlo import gp_rollouts, outside_shares
from aepilco_sym.policy.make import make_policy
from aepilco_sym.runs.folder import load_trials, read_run
from aepilco_sym.runs.replay import trial_gp

BANDS = (0.0, 0.02, 0.05, 0.1, 0.2, 1.01)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--n", type=int, default=1000)
    a = ap.parse_args()
    rows = []
    for d in a.dirs:
        for run in sorted(Path(d).glob("*seed*")):
            saved = read_run(run)
            cfg, p = saved.config, saved.load_problem()
            cons = cfg.constraint_set(p)
            pol = make_policy(p, cfg.policy, cfg.n_centres)
            recs = load_trials(run)
            ev = json.loads((run / "eval.json").read_text()) if (run / "eval.json").exists() \
                else None
            for k in range(1, len(recs)):
                gp = trial_gp(p, recs, k, cfg)
                q = []
                for noise in (False, True):
                    xs = gp_rollouts(p, gp, pol, recs[k].theta, a.n,
                                     np.random.default_rng([cfg.seed, k, 7]), noise=noise)
                    q.append(outside_shares(cons, p, xs)[1])
                real = int(np.sum(recs[k].real_violations))
                extra = ""
                if ev is not None and ev["trial"] == k:
                    extra = f"  final policy: {ev['n_outside']} of {ev['n_starts']} starts leave"
                rows.append((q[0], q[1], real > 0))
                print(f"{run.name} trial {k:2d}: N {recs[k].n_train:3d}  MC outside: latent "
                      f"{q[0]:.3f}, noisy {q[1]:.3f};  real steps outside {real:2d}; predicted "
                      f"margin {np.min(recs[k].pred_margin):+.3f}{extra}", flush=True)
    r = np.array(rows, float)
    for col, name in ((0, "latent"), (1, "noisy")):
        print(f"\nMC share ({name}) band: trials, real rollouts that left the track")
        for lo, hi in zip(BANDS[:-1], BANDS[1:], strict=True):
            sel = (r[:, col] >= lo) & (r[:, col] < hi)
            if sel.any():
                print(f"  [{lo:.2f}, {min(hi, 1):.2f}): {sel.sum():3d} trials, "
                      f"{int(r[sel, 2].sum()):3d} left ({r[sel, 2].mean():.0%}); "
                      f"mean MC share {r[sel, col].mean():.3f}")


if __name__ == "__main__":
    main()
