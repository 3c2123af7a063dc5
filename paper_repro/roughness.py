"""How rough is a saved trial's objective at the policy it kept? (the 'line search failed' rows)

    python -m paper_repro.roughness RUN_FOLDER TRIAL [TRIAL ...] [--directions 3]

For each trial (aepilco_sym.runs.replay_trial rebuilds its objective) and a few random unit
directions d: the round-off noise of J along d (standard deviation of J(theta + h d) about
its straight-line fit, 11 points with |h| <= 1e-6, where J itself changes by less than
|dJ/dtheta| * 1e-6), the slope dJ/dtheta . d against a central difference at h = 1e-4, and
the same for the cost part alone (alpha = 0). Also the smallest eigenvalue of the predicted
Sigma_t over the horizon.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from aepilco_sym.objective import make_objective
from aepilco_sym.runs import replay_trial


def _noise_and_slopes(obj, theta, d):
    hs = np.linspace(-1e-6, 1e-6, 11)
    J = np.array([obj.value(theta + h * d) for h in hs])
    noise = float(np.std(J - np.polyval(np.polyfit(hs, J, 1), hs)))
    _, g = obj.value_and_grad(theta)
    fd = (obj.value(theta + 1e-4 * d) - obj.value(theta - 1e-4 * d)) / 2e-4
    return noise, float(g @ d), float(fd)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m paper_repro.roughness")
    ap.add_argument("run", type=Path)
    ap.add_argument("trials", type=int, nargs="+")
    ap.add_argument("--directions", type=int, default=3)
    a = ap.parse_args(argv)
    for k in a.trials:
        try:
            rp = replay_trial(a.run, k)
        except ValueError as exc:
            ap.error(str(exc))
        obj, theta = rp.objective, rp.record.theta
        cost_only = make_objective(obj.problem, None, None, gp=obj.gp, alpha=0.0,
                                   policy=obj.policy, backend=rp.config.backend)
        Sig = obj.breakdown(theta)["Sigma"]
        lam = min(np.linalg.eigvalsh((S + S.T) / 2).min() for S in Sig)
        print(f"trial {k}: alpha {rp.record.alpha:g}, search ended '{rp.record.opt_status}' "
              f"after {rp.record.opt_evals} evaluations; min eig Sigma_t {lam:.2e}")
        rng = np.random.default_rng(k)
        for _ in range(a.directions):
            d = rng.standard_normal(len(theta))
            d /= np.linalg.norm(d)
            for name, o in (("J", obj), ("cost part", cost_only)):
                noise, slope, fd = _noise_and_slopes(o, theta, d)
                print(f"  {name:9s}: noise {noise:.1e}, slope {slope:+.3e}, "
                      f"central difference {fd:+.3e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
