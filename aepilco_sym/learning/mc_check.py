"""The post-search Monte Carlo check of the chance constraints (LearnerConfig.mc_check).

The constraints hold moment matching's one Gaussian per step inside the bounds, and that
Gaussian understates the tails of a swing-up, whose closed loop is bimodal when the policy
fails from a few starts. Rollouts through the trial's own GP (learning/gp_monte_carlo.py)
see those tails: over the 92 constrained cart-pole trials of
bench/results/constraints-0.35-risk0.01 (per-step risk 0.01), 4 real rollouts left the track
where the samples' share outside averaged 3.5 %, and none of the 40 trials whose share was
below 2 % left it (bench/results/constraints-calibration/).

So after a trial's search the learner samples its policy's closed loop; while more than
``mc_share`` of the ``mc_check`` rollouts leave a bound, it searches again, warm-started from
the policy found, with the per-step risk divided by RISK_STEP (a larger z, so a wider band
inside the bounds), at most ROUNDS times. It keeps the first policy within the share, else
the one with the lowest share (a feasible one first). The policy inputs' noise is the one
the objective assumes (sn^2 / 2 per state with noisy_input, else none).

A wider band can also be met by giving up the task: in that benchmark's Monte Carlo arm two
swing-ups (J 11 and 19) became the hanging pole (J 40, H = 40) after three tightenings. So a
re-search whose J exceeds the first search's by more than ``margin`` * H
(LearnerConfig.mc_margin, 0.15) is rejected and the tightening stops there; the policies
before it compete as above. J is each search's own (IPOPT: the expected cost, plus the
exploration term if any; a BFGS penalty search: with rho P, which a tighter band raises).
The replays of constraints-calibration/tighten_replay.py raised J by at most 4.5 (0.11 H)
where the share fell, and the two collapses by 21 and 29.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from .gp_monte_carlo import gp_rollouts, outside_shares

ROUNDS = 3  # re-searches at most
RISK_STEP = 4.0  # the per-step risk's divisor per re-search


@dataclass
class MCChecked:
    """What the check kept: the search result (evaluations, iterations and history of every
    search made), its objective, and its Monte Carlo share outside (None: no check)."""

    result: object  # optimizer.OptimResult
    objective: object  # objective.numeric.Objective
    share: float | None

    @property
    def risk(self) -> float:
        """The per-step risk of the search that found the policy (its objective's)."""
        return self.objective.risk


def mc_share(objective, theta, n: int, rng: np.random.Generator) -> float:
    """The share of n rollouts through the objective's GP under theta that leave one of its
    constraints at some step."""
    gp = objective.gp
    sd = np.sqrt(gp.noise_variances / 2) if objective.noisy_input else 0.0
    xs = gp_rollouts(objective.problem, gp, objective.policy, theta, n, rng, obs_noise_std=sd)
    return outside_shares(objective.constraints, objective.problem, xs)[1]


def mc_checked(result, objective, n: int, share: float, search: Callable,
               rng: np.random.Generator, margin: float | None) -> MCChecked:
    """The check (module docstring) of ``result``, found on ``objective``, with n rollouts
    (0 or no constraints: no check) allowed ``share`` outside; ``search(objective, theta0)``
    makes the re-searches; a re-search's J may exceed the first's by ``margin`` * H (None:
    by any amount)."""
    if not n or objective.constraints is None:
        return MCChecked(result, objective, None)
    tried, rejected = [], None
    for r in range(ROUNDS + 1):
        if r:
            objective = replace(objective, risk=objective.risk / RISK_STEP)
            result = search(objective, result.theta)
            if margin is not None and result.J > tried[0].result.J + margin * objective.H:
                rejected = result
                break
        tried.append(MCChecked(result, objective, mc_share(objective, result.theta, n, rng)))
        if tried[-1].share <= share:
            break
    kept = tried[-1] if tried[-1].share <= share else min(
        tried, key=lambda t: (not t.result.feasible, t.share, t.result.J))
    searches = [t.result for t in tried] + ([] if rejected is None else [rejected])
    res = kept.result
    note = (f"MC check: {kept.share:.3g} of {n} rollouts outside at per-step risk "
            f"{kept.risk:.3g}, {len(searches) - 1} re-search(es)")
    if rejected is not None:
        note += (f"; the last, at risk {objective.risk:.3g}, rejected: J {rejected.J:.4g} > "
                 f"{tried[0].result.J:.4g} + {margin:g} H")
    total = replace(res, status=f"{res.status} ({note})", J0=searches[0].J0,
                    n_iter=sum(s.n_iter for s in searches),
                    n_eval=sum(s.n_eval for s in searches),
                    n_failed=sum(s.n_failed for s in searches),
                    history=[J for s in searches for J in s.history])
    return replace(kept, result=total)
