"""Share of start states a run's policy solves at several observation-noise levels.

    python bench/results/noisy-input/noise_sweep.py RUN_DIR [TRIAL] [--starts 200]

The policy acts on the true state plus N(0, s^2) per entry (s = 0, 0.01: the plant's, 0.03);
start states and noise come from default_rng([0, 1_000_003]) as in `aepilco eval`.
"""
import argparse

from aepilco_sym.plant import simulator
from aepilco_sym.runs.evaluate import evaluate_policy
from aepilco_sym.runs.folder import read_run
from aepilco_sym.runs.policy import load_run_policy

ap = argparse.ArgumentParser()
ap.add_argument("run")
ap.add_argument("trial", type=int, nargs="?")
ap.add_argument("--starts", type=int, default=200)
a = ap.parse_args()
rule = read_run(a.run).config.success_rule()
rp = load_run_policy(a.run, a.trial, None)
for s in (0.0, 0.01, 0.03):
    ev = evaluate_policy(rp.problem, rp.policy, rp.theta, rule, n_starts=a.starts, seed=0,
                         trial=rp.trial, collect=simulator(rp.problem, obs_noise_std=s))
    print(f"trial {rp.trial}, observation noise std {s:g}: {100 * ev.success_rate:.1f}% of "
          f"{a.starts} starts, mean real J {ev.real_cost.sum(1).mean():.2f}")
