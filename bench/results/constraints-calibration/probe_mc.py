"""Where do a constrained run's real violations come from: the model, or moment matching?

    python bench/results/constraints-calibration/probe_mc.py RUN_DIR TRIAL [--starts 100]

For trial TRIAL of a constrained cart-pole run (its .npz files needed), the cart position
x_t under that trial's policy three ways, from start states x0 ~ N(mu0, S0):

* MM: the moment-matched Gaussian the policy search constrained (the record's
  pred_con_mean / pred_con_std);
* GP-MC: Monte Carlo through the trial's own GP model: x_{t+1} = x_t + f, f drawn from
  the GP's predictive N(mean, var + sn^2) at (x_t, pi(x_t + obs noise)), independently per
  step and output;
* plant: Monte Carlo on the true plant (plant.simulator, the learner's observation noise).

MM against GP-MC isolates the Gaussian approximation (same model); GP-MC against the plant
isolates the model's error. Prints every 4th step's mean and std, and each Monte Carlo's
largest per-step and whole-rollout share of start states outside |x| <= the run's limit.
"""

from __future__ import annotations

import argparse

import numpy as np

from aepilco_sym.plant import simulator
from aepilco_sym.policy.make import actions
from aepilco_sym.runs.folder import trial_npz
from aepilco_sym.runs.policy import load_run_policy
from aepilco_sym.runs.replay import replay_trial

OBS_NOISE = 0.01  # plant.simulator's default, what the learner's rollouts used


def gp_monte_carlo(problem, gp, act, n: int, rng) -> np.ndarray:
    """x_t (n, H) of n rollouts through the GP (module docstring)."""
    D = gp.D
    sn2 = np.exp(2 * gp.hyp[D + 1])  # (E,) noise variances
    xs = np.asarray(problem.mu0) + np.asarray(problem.s0_std) * rng.standard_normal(
        (n, problem.n_state))
    out = np.empty((n, problem.horizon))
    for t in range(problem.horizon):
        u = np.array([act(x + OBS_NOISE * rng.standard_normal(x.shape), t) for x in xs])
        mean, var = gp.predict(problem.gp_inputs(xs, u.reshape(n, -1)))
        xs = xs + mean + np.sqrt(var + sn2) * rng.standard_normal(mean.shape)
        out[:, t] = xs[:, 0]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("trial", type=int)
    ap.add_argument("--starts", type=int, default=100)
    a = ap.parse_args()
    replay = replay_trial(a.run_dir, a.trial)  # the trial's GP, as its search saw it
    gp, rec = replay.objective.gp, replay.record
    (_, lo, hi), = replay.config.constraints  # the benchmark's one track limit on x
    rp = load_run_policy(a.run_dir, a.trial)
    p = rp.problem

    def act(x_obs, _t):
        return actions(p, rp.policy, rp.theta, x_obs)[0]

    rng = np.random.default_rng([a.trial, 5])
    sim = simulator(p, OBS_NOISE)
    runs = {"GP-MC": gp_monte_carlo(p, gp, act, a.starts, rng),
            "plant": np.array([sim(act, p.horizon, rng).x_true[1:, 0]
                               for _ in range(a.starts)])}
    with np.load(f"{a.run_dir}/{trial_npz(a.trial)}") as z:
        mm_mean, mm_std = z["pred_con_mean"][0], z["pred_con_std"][0]
    np.set_printoptions(precision=3, suppress=True, linewidth=160)
    print(f"{a.run_dir} trial {a.trial}: N = {rec.n_train}, limit [{lo}, {hi}], "
          f"steps 1, 5, ..., 37")
    print(f"MM     mean {mm_mean[::4]}\n       std  {mm_std[::4]}")
    for name, x in runs.items():
        out = (x < lo) | (x > hi)
        print(f"{name:6} mean {x.mean(0)[::4]}\n       std  {x.std(0)[::4]}   outside: at "
              f"most {out.mean(0).max():.2f} of the starts at one step, {out.any(1).mean():.2f}"
              " at some step")


if __name__ == "__main__":
    main()
