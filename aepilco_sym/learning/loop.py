"""The learning loop (paper Algorithm 1): random rollouts, then per trial
train the GP on all data -> optimise the policy on J -> run it on the true plant -> add data.

The loop yields one ``TrialRecord`` per finished trial and neither prints nor writes files:
the command line and runs/ do that. Rollouts come from a rollout source ``collect(policy_fn,
n_steps, rng)`` (plant.Collect): by default the built-in plant from the problem's start
distribution (plant.simulator), or any other, such as a Gymnasium environment
(envs.env_rollouts; this layer does not import gymnasium). Every trial draws its random
numbers from its own generator, ``default_rng([seed, trial])``, so a run resumed from saved
records gives the same numbers as an uninterrupted one.

A search that lowers J not at all (its warm start where the predicted cost is flat) is
followed by one from a fresh draw of the initial policy (LearnerConfig.fresh_start), and so is
every search of a run that is stuck: its last few trials failed and barely lowered J
(LearnerConfig.stuck_trials).

With chance constraints (LearnerConfig.constraints, or the system's own) every policy search
keeps the predicted states within their bounds (IPOPT: as constraints; the BFGS searches: as
the penalty rho P), and every record holds the predicted margins of the policy kept and the
real violations of its rollouts (the random rollouts' too: they are not constrained). With
LearnerConfig.mc_check, rollouts through the GP check each search's policy and tighten the
per-step risk while too many of them leave a bound (learning/mc_check.py).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace

import numpy as np

from ..codegen.compiled import CompiledObjective
from ..gp.model import fit_gp
from ..objective.constraints import risk_z
from ..objective.numeric import make_objective
from ..plant import Collect, Rollout, random_policy, simulator
from ..policy.make import actions, make_policy
from ..problems.base import Problem
from .auto_alpha import auto_alpha
from .config import LearnerConfig
from .mc_check import mc_checked
from .optimizer import optimize_policy
from .records import TrialRecord, band_exits, rollout_violations

log = logging.getLogger(__name__)
#: what a trial's status says when the stuck rule searched again (bench_constraints prefix
#: finds the first such trial by it)
STUCK_WORDS = "barely lowered J"


def data_from_rollouts(problem: Problem, rollouts: Sequence[Rollout]):
    """GP training set from rollouts: X (n, D) = [policy inputs of x_obs; u], Y = diffs."""
    X = [problem.gp_inputs(r.x_obs[:-1], r.u) for r in rollouts]
    Y = [np.diff(r.x_obs, axis=0) for r in rollouts]
    return np.concatenate(X), np.concatenate(Y)


def _checked(roll, p: Problem, H: int) -> Rollout:
    """The rollout source's result, if it is a Rollout of H steps of p's sizes."""
    want = {"x_true": (H + 1, p.n_state), "x_obs": (H + 1, p.n_state), "u": (H, p.n_actions),
            "cost": (H + 1,)}
    if not isinstance(roll, Rollout):
        raise ValueError(f"the rollout source returned {type(roll).__name__}, not a Rollout")
    got = {k: np.shape(getattr(roll, k)) for k in want}
    bad = [k for k in want if got[k] != want[k]]
    if bad:
        raise ValueError(f"the rollout source returned a Rollout with shapes "
                         f"{ {k: got[k] for k in bad} }, expected { {k: want[k] for k in bad} } "
                         f"for {H} steps of {p.name!r}")
    return roll


def _nan_vec(n: int) -> np.ndarray:
    return np.full(n, np.nan)


#: a search that lowers J by less than this (relative) made no progress (_search)
NO_PROGRESS = 1e-9


def stuck(history: Sequence[TrialRecord], config: LearnerConfig) -> bool:
    """Whether the last ``config.stuck_trials`` controlled trials all failed and each lowered
    J by less than ``config.stuck_rtol`` relative to its start (a plateau of the predicted
    cost that warm starts do not leave)."""
    K = config.stuck_trials
    if not K:
        return False
    last = [r for r in history if r.trial > 0][-K:]
    return len(last) == K and all(
        not r.success and r.J0 - r.J < config.stuck_rtol * abs(r.J0) for r in last)


def explores(history: Sequence[TrialRecord], config: LearnerConfig) -> bool:
    """Whether the next trial of a PILCO run with ``config.stuck_explore`` adds the
    information-gain term: from the first trial at which the run is stuck (``stuck``) until
    its first success; with ``stuck_explore_once`` in every other trial while it is stuck
    (not after a trial that explored). A PILCO trial explored when its record's alpha is > 0
    (PILCO's own weight is 0)."""
    controlled = [r for r in history if r.trial > 0]
    if config.stuck_explore is None or config.method != "pilco" \
            or any(r.success for r in controlled):
        return False
    explored = bool(controlled) and controlled[-1].alpha > 0
    if config.stuck_explore_once:
        return not explored and stuck(history, config)
    return explored or stuck(history, config)


def _search_kw(config: LearnerConfig, k: int, cb) -> dict:
    """optimize_policy's settings for trial k's searches."""
    return {"method": config.optimizer, "max_iter": config.search_budget(k),
            "stall": config.stall(), "callback": cb, "feasible_polish": config.feasible_polish}


def _search(obj, theta0: np.ndarray, config: LearnerConfig, p: Problem, k: int, cb,
            is_stuck: bool = False):
    """Trial k's policy search from theta0. When it lowers J not at all and
    ``config.fresh_start`` is on, or when the run ``is_stuck`` (see ``stuck``), a second search
    starts from a fresh draw of the initial policy (default_rng([seed, k, 1])); the lower J is
    kept. IPOPT's J may rise to reach the bounds, so for IPOPT only ``is_stuck`` starts the
    second search, and a feasible result beats an infeasible one before J is compared. The
    result's J0 stays the warm start's; evaluations and iterations are those of both
    searches."""
    kw = _search_kw(config, k, cb)
    res = optimize_policy(obj, theta0, **kw)
    ipopt = config.optimizer == "ipopt"
    flat = config.fresh_start and not ipopt and not res.J < res.J0 - NO_PROGRESS * abs(res.J0)
    if not (flat or is_stuck):
        return res
    why = "the warm start made no progress" if flat else \
        f"the last {config.stuck_trials} trials failed and {STUCK_WORDS}"
    fresh = obj.policy.initial_params(p, np.random.default_rng([config.seed, k, 1]))
    again = optimize_policy(obj, fresh, **kw)
    log.info("trial %d: %s (J %.6g); fresh start: J %.6g", k, why, res.J, again.J)
    if ipopt and again.feasible != res.feasible:  # a feasible point beats an infeasible one
        wins = bool(again.feasible)
        note = "fresh start kept: feasible" if wins else "fresh start infeasible"
    else:
        wins = again.J < res.J
        note = "fresh start kept" if wins else f"fresh start not lower: {again.J:.6g}"
    kept = again if wins else res
    return replace(kept, J0=res.J0, status=f"{kept.status} ({note}; {why})",
                   n_iter=res.n_iter + again.n_iter,
                   n_eval=res.n_eval + again.n_eval, n_failed=res.n_failed + again.n_failed,
                   history=res.history + again.history)


def _constraint_fields(parts: dict, res) -> dict:
    """The record's predicted-constraint fields from a breakdown and a search result."""
    if "margin" not in parts:
        return {}
    return {"pred_margin": parts["margin"], "pred_con_mean": parts["con_mu"],
            "pred_con_std": parts["con_sd"], "penalty": parts["penalty"],
            "opt_feasible": res.feasible, "opt_restored": res.restored}


def _violation_fields(cons, problem: Problem, rolls, parts=None, risk=None) -> dict:
    """The record's real-violation fields (none without constraints), and with a prediction
    (a breakdown's con_mu, con_sd and the per-step risk) its one rollout's band exits."""
    if cons is None:
        return {}
    count, worst = rollout_violations(cons, problem, rolls)
    out = {"real_violations": count, "real_violation_max": worst}
    if parts is not None:
        out["real_band_exits"] = band_exits(cons, problem, rolls[0], parts["con_mu"],
                                            parts["con_sd"], risk_z(risk))
    return out


def learn(problem: Problem, config: LearnerConfig, history: Sequence[TrialRecord] = (),
          progress: Callable[[int, int, float], None] | None = None,
          collect: Collect | None = None) -> Iterator[TrialRecord]:
    """Learn to control ``problem`` with ``config`` (or continue after ``history``); yields
    one record per trial.

    ``progress(trial, n_eval, best_J)`` is called during policy optimisation. ``collect``
    (policy_fn, n_steps, rng) -> Rollout runs every rollout, each with the trial's generator
    (None: plant.simulator(problem), which needs the problem's ODE).
    """
    if not isinstance(problem, Problem):
        raise ValueError(f"problem must be a Problem, got {problem!r}")
    if not isinstance(config, LearnerConfig):
        raise ValueError(f"config must be a LearnerConfig, got {config!r}")
    p = problem
    collect = simulator(p) if collect is None else collect
    if not callable(collect):
        raise ValueError(f"collect must be callable (policy_fn, n_steps, rng) -> Rollout, got "
                         f"{collect!r}")
    rule = config.success_rule()
    config.alpha_0(p.default_alpha)  # an AEPILCO run without a weight fails here, not later
    cons = config.constraint_set(p)  # and an unknown constrained state
    H = p.horizon
    history = list(history)
    if history and history[0].trial != 0:
        raise ValueError("history must start with the random-rollout record (trial 0)")
    if not history:
        rng = np.random.default_rng([config.seed, 0])
        cpu = time.process_time()
        t = time.perf_counter()
        rolls = [_checked(collect(random_policy(p, rng), H, rng), p, H)
                 for _ in range(config.n_random)]
        nan = _nan_vec(H)
        rec = TrialRecord(0, 0, 0.0, 0.0, 0.0, time.perf_counter() - t, "random", 0, 0,
                          math.nan, math.nan, nan, nan, rolls[-1].cost[1:],
                          rolls[-1].x_true[-1], rule(rolls[-1].cost[1:]), rolls,
                          t_cpu=time.process_time() - cpu, **_violation_fields(cons, p, rolls))
        history.append(rec)
        yield rec
    rollouts = [r for rec in history for r in rec.rollouts]
    last = history[-1]
    theta, hyp, Xu = last.theta, last.hyp, last.Xu
    for k in range(last.trial + 1, config.trials + 1):
        if config.finished(history):
            return
        rng = np.random.default_rng([config.seed, k])
        cpu = time.process_time()
        X, Y = data_from_rollouts(p, rollouts)
        t = time.perf_counter()
        sparse = len(X) > p.n_inducing
        gp = fit_gp(X, Y, seed=config.seed + k, hyp0=hyp, n_inducing=p.n_inducing,
                    settings=config.gp_settings(len(X), p.n_inducing),
                    Xu0=Xu if (sparse and Xu is not None) else None)
        t_gp = time.perf_counter() - t
        explore = explores(history, config)  # exploration on demand: a stuck PILCO run
        mode = "info-gain" if explore else config.exploration
        alpha = 0.0 if config.alpha_auto or explore else config.alpha_at(k, p.default_alpha)
        mix = config.start_mixture_at(history, cons is not None)
        t = time.perf_counter()
        obj = make_objective(p, None, None, gp=gp, alpha=alpha, seed=config.seed,
                             literal_sign=config.literal_sign, backend=config.backend,
                             policy=make_policy(p, config.policy, config.n_centres),
                             exploration=mode, constraints=cons,
                             risk=config.risk, constraint_form=config.constraint_form,
                             penalty=config.penalty_weight,  # IPOPT: of its first search
                             noisy_input=config.noisy_input, start_mixture=mix)
        theta0 = obj.initial_params() if theta is None else theta
        if config.alpha_auto or explore:
            solved = sum(r.success for r in history if r.trial > 0)
            fraction = config.stuck_explore if explore else config.auto_fraction
            alpha = auto_alpha(obj.breakdown(theta0), mode, fraction, solved)
            obj = obj.with_alpha(alpha)
        obj = obj.with_reference(theta0)  # 'normalised': its term is 0 at the start policy
        if config.c_objective:
            obj = CompiledObjective(obj)
        cb = None if progress is None else (lambda n, J, best, k=k: progress(k, n, best))
        res = _search(obj, theta0, config, p, k, cb, not explore and stuck(history, config))
        checked = mc_checked(res, obj, config.mc_check, config.mc_share,  # tails: mc_check.py
                             lambda o, th, k=k, cb=cb: optimize_policy(
                                 o, th, **_search_kw(config, k, cb)),
                             np.random.default_rng([config.seed, k, 2]), config.mc_margin)
        res, obj = checked.result, checked.objective
        t_opt = time.perf_counter() - t
        theta = res.theta
        parts = obj.breakdown(theta)
        t = time.perf_counter()
        def act(x_obs, _t, theta=theta, pol=obj.policy):
            return actions(p, pol, theta, x_obs)[0]

        roll = _checked(collect(act, H, rng), p, H)
        t_roll = time.perf_counter() - t
        real = roll.cost[1:]
        hyp, Xu = gp.hyp, (gp.X if gp.sparse else None)
        rec = TrialRecord(k, len(X), alpha, t_gp, t_opt, t_roll, res.status, res.n_iter,
                          res.n_eval, res.J0, res.J, parts["Ec"],
                          np.sqrt(np.maximum(parts["Vc"], 0)), real, roll.x_true[-1],
                          rule(real), [roll], hyp, Xu, theta, parts["logdet"],
                          opt_failed=res.n_failed, gp_evals=gp.train_evals,
                          t_cpu=time.process_time() - cpu,
                          exploration=mode,
                          J_cost=parts["cost"], J_explore=parts["explore"],
                          pred_info=parts["info"], start_mixture=mix,
                          **_constraint_fields(parts, res),
                          mc_outside=checked.share,
                          mc_risk=None if checked.share is None else checked.risk,
                          **_violation_fields(cons, p, [roll], parts, checked.risk))
        rollouts.append(roll)
        history.append(rec)
        log.info("trial %d: N=%d J=%.3f success=%s", k, len(X), res.J, rec.success)
        yield rec
