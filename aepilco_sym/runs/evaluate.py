"""How robust is a learned policy? Run it from many start states on the true plant.

``evaluate_policy`` draws ``n_starts`` start states from the system's start distribution
N(mu0, S0), runs the deterministic policy on the true plant (observation noise as in
learning; or on the run's rollout source, such as its Gymnasium environment) and applies the
run's success rule to each rollout. ``evaluate_run`` does that for
the policy a run folder hands over (its latest trial that succeeded, else its last; or a
chosen trial) and writes eval.json and eval.png beside it. For a constrained run it also
counts the start states from which the policy left the constraints: the real probability of
a violation, which the chance constraint bounds only under the model.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..learning.records import SuccessRule, rollout_violations
from ..plant import Collect, simulator
from ..policy.make import actions
from ..problems.base import Problem
from ..util.validate import integer
from .folder import atomic_write, read_run
from .plots import plot_evaluation
from .policy import load_run_policy

EVAL = "eval.json"


@dataclass(frozen=True)
class Evaluation:
    """Rollouts of one policy from ``n_starts`` start states."""

    trial: int  # the trial whose policy was run
    n_starts: int
    seed: int
    success: np.ndarray  # (n_starts,) bool, the success rule per rollout
    real_cost: np.ndarray  # (n_starts, H) true-state cost at t = 1..H
    outside: np.ndarray | None = None  # (n_starts,) steps t = 1..H of each rollout with the
    # true state outside the run's constraints; None: an unconstrained run

    @property
    def n_outside(self) -> int | None:
        """Start states from which the policy left the constraints at some step."""
        return None if self.outside is None else int(np.sum(self.outside > 0))

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.success))

    def summary(self) -> dict:
        return {"trial": self.trial, "n_starts": self.n_starts, "seed": self.seed,
                "success_rate": self.success_rate, "n_success": int(np.sum(self.success)),
                "mean_cost": float(np.mean(self.real_cost))} | (
            {} if self.outside is None else
            {"n_outside": self.n_outside, "steps_outside": int(np.sum(self.outside))})


def evaluate_policy(problem: Problem, policy, theta, rule: SuccessRule, *, n_starts: int = 100,
                    seed: int = 0, trial: int = -1, collect: Collect | None = None,
                    constraints=None) -> Evaluation:
    """Run ``policy`` (parameters theta) from n_starts states x0 ~ N(mu0, S0); the random
    numbers come from default_rng([seed, 1_000_003]), apart from the learner's. ``collect``:
    the rollout source (None: plant.simulator(problem)); ``constraints`` (a
    problems.ConstraintSet, or None): count each rollout's steps outside them."""
    n_starts = integer(n_starts, "n_starts")
    collect = simulator(problem) if collect is None else collect
    rng = np.random.default_rng([integer(seed, "seed", 0), 1_000_003])
    theta = np.asarray(theta, float)

    def act(x_obs, _t):
        return actions(problem, policy, theta, x_obs)[0]

    costs, ok, out = [], [], []
    for _ in range(n_starts):
        r = collect(act, problem.horizon, rng)
        costs.append(r.cost[1:])
        ok.append(rule(r.cost[1:]))
        if constraints is not None:
            out.append(int(np.sum(rollout_violations(constraints, problem, [r])[0])))
    return Evaluation(trial, n_starts, seed, np.array(ok), np.array(costs),
                      None if constraints is None else np.array(out, dtype=np.int64))


def evaluate_run(run_dir, *, n_starts: int = 100, trial: int | None = None, seed: int = 0,
                 problem: Problem | None = None, plot: bool = True,
                 collect: Collect | None = None) -> Evaluation:
    """Evaluate the policy a run folder hands over (load_run_policy), or ``trial``'s, on
    ``collect`` (None: the built-in plant); writes eval.json (and eval.png) there."""
    run_dir = Path(run_dir)
    rp = load_run_policy(run_dir, trial, problem)
    config = read_run(run_dir).config
    ev = evaluate_policy(rp.problem, rp.policy, rp.theta, config.success_rule(),
                         n_starts=n_starts, seed=seed, trial=rp.trial, collect=collect,
                         constraints=config.constraint_set(rp.problem))
    atomic_write(run_dir / EVAL, json.dumps(ev.summary(), indent=2).encode())
    if plot:
        plot_evaluation(ev, rp.problem, run_dir / "eval.png")
    return ev
