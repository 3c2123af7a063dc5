"""The learning loop (paper Algorithm 1): random rollouts, then per trial
train the GP on all data -> optimise the policy on J -> run it on the true plant -> add data.

The loop yields one ``TrialRecord`` per finished trial and neither prints nor writes files:
the command line (cli.py) does that. Every trial draws its random numbers from its own
generator, ``default_rng([seed, trial])``, so a run resumed from saved records gives the same
numbers as an uninterrupted one.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from .api import make_objective
from .gp import fit_gp
from .gp_train import GPTrainSettings
from .optimize import METHODS as OPTIMIZERS
from .optimize import optimize_policy
from .plant import Rollout, random_policy, simulate
from .problems import PROBLEMS, Problem, get_problem

log = logging.getLogger(__name__)

METHODS = ("pilco", "aepilco")

#: The paper's fixed exploration weights (section 4.3) per system.
PAPER_ALPHA = {"cartpole": 0.3, "pendubot": 0.005, "double_pendulum": 0.001,
               "cart_double_pendulum": 0.0002}


@dataclass(frozen=True)
class SuccessRule:
    """A trial succeeds when the real (noise-free) cost is below ``threshold`` at each of the
    last ``hold_steps`` steps of its rollout (the paper: reach the target, hold >= 10 steps)."""

    threshold: float = 0.1
    hold_steps: int = 10

    def __post_init__(self):
        if not (math.isfinite(self.threshold) and self.threshold > 0):
            raise ValueError(f"success threshold must be a positive number, got {self.threshold}")
        if self.hold_steps < 1:
            raise ValueError(f"hold_steps must be >= 1, got {self.hold_steps}")

    def __call__(self, real_cost: np.ndarray) -> bool:
        tail = np.asarray(real_cost)[-self.hold_steps:]
        return bool(len(tail) == self.hold_steps and np.all(tail < self.threshold))


@dataclass(frozen=True)
class LearnerConfig:
    """Settings of one learning run."""

    problem: str = "cartpole"
    """System name (see ``aepilco list``)."""
    method: str = "pilco"
    """'pilco' (alpha = 0) or 'aepilco' (exploration weight alpha)."""
    alpha: float | None = None
    """AEPILCO's exploration weight (alpha_0 when decaying); None = the paper's value."""
    alpha_decay: float | None = None
    """omega of alpha_t = alpha_0 exp(-omega t) (paper Eq. 20); None = fixed alpha."""
    literal_sign: bool = False
    """Use Eq. 12's printed sign (alpha > 0 penalises entropy) instead of rewarding entropy."""
    trials: int = 10
    """Number of controlled trials after the random rollouts."""
    n_random: int = 1
    """Number of random rollouts before trial 1."""
    seed: int = 0
    optimizer: str = "bfgs"
    """'bfgs' (scipy L-BFGS-B) or 'ipopt'."""
    max_iter: int = 150
    """Policy optimiser iterations per trial (the reference: 150 line searches)."""
    n_centres: int | None = None
    """RBF centres; None = the problem's setting."""
    kernel: str = "auto"
    """Q kernel: 'auto', 'compiled' or 'graph'."""
    compiled: bool = False
    """Optimise with the code-generated objective (codegen.CompiledObjective, compiled once
    per shape and cached); same numbers, self-contained C."""
    gp_max_iter: int = 300
    """GP hyperparameter optimiser iterations (full GP)."""
    fitc_max_iter: int = 100
    """Iterations of the joint FITC optimisation (inducing inputs + hyperparameters)."""
    success_threshold: float = 0.1
    success_hold: int = 10
    stop_after_success: int | None = None
    """End the run this many trials after its first successful trial (0 = at it); None =
    always run all ``trials``. Saves compute where only trials-to-success is wanted."""

    def __post_init__(self):
        if self.problem not in PROBLEMS:
            raise ValueError(f"unknown problem {self.problem!r}; known: {', '.join(PROBLEMS)}")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {OPTIMIZERS}, got {self.optimizer!r}")
        for name in ("alpha", "alpha_decay"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"{name} must be a finite number, got {v!r}")
        if self.alpha_decay is not None and self.alpha_decay < 0:
            raise ValueError(f"alpha_decay must be >= 0, got {self.alpha_decay}")
        for name in ("trials", "n_random", "max_iter", "gp_max_iter", "fitc_max_iter"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.n_centres is not None and (not isinstance(self.n_centres, int)
                                           or self.n_centres < 1):
            raise ValueError(f"n_centres must be a positive integer, got {self.n_centres!r}")
        v = self.stop_after_success
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
            raise ValueError(f"stop_after_success must be None or an integer >= 0, got {v!r}")
        SuccessRule(self.success_threshold, self.success_hold)

    def finished(self, records: Sequence[TrialRecord]) -> bool:
        """Whether a run with these records is over: all trials done, or the
        ``stop_after_success`` trials after the first success are done."""
        if records and records[-1].trial >= self.trials:
            return True
        first, _ = trials_to_success(records)
        return (self.stop_after_success is not None and first is not None
                and records[-1].trial >= first + self.stop_after_success)

    def alpha_at(self, trial: int) -> float:
        """Exploration weight used in trial ``trial`` (1-based)."""
        if self.method == "pilco":
            return 0.0
        a0 = PAPER_ALPHA.get(self.problem, 0.0) if self.alpha is None else float(self.alpha)
        if self.alpha_decay is None:
            return a0
        return a0 * math.exp(-self.alpha_decay * trial)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> LearnerConfig:
        """Inverse of to_dict for a saved config; settings added later take their defaults
        and keys this version does not know are ignored."""
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})


@dataclass
class TrialRecord:
    """Everything about one finished trial (trial 0 = the random rollouts)."""

    trial: int
    n_train: int  # GP training points used to plan this trial (0 for the random rollouts)
    alpha: float
    t_gp: float
    t_opt: float
    t_rollout: float
    opt_status: str
    opt_iters: int
    opt_evals: int
    J0: float
    J: float
    pred_cost: np.ndarray  # (H,) E[c_t], t = 1..H
    pred_cost_std: np.ndarray  # (H,) sqrt(Var[c_t])
    real_cost: np.ndarray  # (H,) cost of the true state at t = 1..H (of the last rollout)
    final_state: np.ndarray  # (D0,) true final state
    success: bool
    rollouts: list[Rollout] = field(default_factory=list)
    hyp: np.ndarray | None = None  # GP hyperparameters used to plan this trial
    Xu: np.ndarray | None = None  # FITC inducing inputs, if sparse
    theta: np.ndarray | None = None  # policy parameters run in this trial
    pred_logdet: np.ndarray | None = None  # (H,) predicted ln|Sigma_t|, t = 1..H
    opt_failed: int | None = None  # policy-search evaluations with a non-finite J or gradient
    # (None: not recorded, runs saved before this field existed)

    def summary(self) -> dict:
        """JSON-friendly scalars and short vectors (no rollouts)."""
        out = {k: v for k, v in asdict(self).items()
               if k not in ("rollouts", "hyp", "Xu", "theta", "pred_logdet")}
        return {k: _jsonable(v) for k, v in out.items()}


def _jsonable(v):
    """numpy arrays to lists and NaN to None, so the JSON is strict."""
    if isinstance(v, np.ndarray):
        return [None if not np.isfinite(x) else float(x) for x in v.ravel()]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def data_from_rollouts(problem: Problem, rollouts: Sequence[Rollout]):
    """GP training set from rollouts: X (n, D) = [policy inputs of x_obs; u], Y = diffs."""
    X = [problem.gp_inputs(r.x_obs[:-1], r.u) for r in rollouts]
    Y = [np.diff(r.x_obs, axis=0) for r in rollouts]
    return np.concatenate(X), np.concatenate(Y)


def _nan_vec(n: int) -> np.ndarray:
    return np.full(n, np.nan)


def learn(config: LearnerConfig, history: Sequence[TrialRecord] = (),
          progress: Callable[[int, int, float], None] | None = None) -> Iterator[TrialRecord]:
    """Run (or continue after ``history``) a learning run; yields one record per trial.

    ``progress(trial, n_eval, best_J)`` is called during policy optimisation.
    """
    p = get_problem(config.problem)
    rule = SuccessRule(config.success_threshold, config.success_hold)
    H = p.horizon
    history = list(history)
    if history and history[0].trial != 0:
        raise ValueError("history must start with the random-rollout record (trial 0)")
    if not history:
        rng = np.random.default_rng([config.seed, 0])
        t = time.perf_counter()
        rolls = [simulate(p, rng.multivariate_normal(p.m0, p.S0), random_policy(p, rng), H, rng)
                 for _ in range(config.n_random)]
        nan = _nan_vec(H)
        rec = TrialRecord(0, 0, 0.0, 0.0, 0.0, time.perf_counter() - t, "random", 0, 0,
                          math.nan, math.nan, nan, nan, rolls[-1].cost[1:],
                          rolls[-1].x_true[-1], rule(rolls[-1].cost[1:]), rolls)
        history.append(rec)
        yield rec
    rollouts = [r for rec in history for r in rec.rollouts]
    last = history[-1]
    theta, hyp, Xu = last.theta, last.hyp, last.Xu
    gp_settings = GPTrainSettings(max_iter=config.gp_max_iter)
    fitc_settings = GPTrainSettings(max_iter=config.fitc_max_iter)
    for k in range(last.trial + 1, config.trials + 1):
        if config.finished(history):
            return
        rng = np.random.default_rng([config.seed, k])
        X, Y = data_from_rollouts(p, rollouts)
        t = time.perf_counter()
        sparse = len(X) > p.n_inducing
        gp = fit_gp(X, Y, seed=config.seed + k, hyp0=hyp, n_inducing=p.n_inducing,
                    settings=fitc_settings if sparse else gp_settings,
                    Xu0=Xu if (sparse and Xu is not None) else None)
        t_gp = time.perf_counter() - t
        alpha = config.alpha_at(k)
        t = time.perf_counter()
        obj = make_objective(p, None, None, gp=gp, alpha=alpha, seed=config.seed,
                             n_centres=config.n_centres, literal_sign=config.literal_sign,
                             kernel=config.kernel)
        if config.compiled:
            from .codegen import CompiledObjective

            obj = CompiledObjective(obj)
        theta0 = obj.initial_params() if theta is None else theta
        cb = None if progress is None else (lambda n, J, best, k=k: progress(k, n, best))
        res = optimize_policy(obj, theta0, method=config.optimizer, max_iter=config.max_iter,
                              callback=cb)
        t_opt = time.perf_counter() - t
        theta = res.theta
        parts = obj.breakdown(theta)
        t = time.perf_counter()
        pol = obj.policy

        def act(x_obs, _t, theta=theta, pol=pol, pi=tuple(p.policy_idx)):
            return pol.evaluate(theta, p.augment(x_obs)[list(pi)])[0]

        roll = simulate(p, rng.multivariate_normal(p.m0, p.S0), act, H, rng)
        t_roll = time.perf_counter() - t
        real = roll.cost[1:]
        hyp, Xu = gp.hyp, (gp.X if gp.sparse else None)
        rec = TrialRecord(k, len(X), alpha, t_gp, t_opt, t_roll, res.status, res.n_iter,
                          res.n_eval, res.J0, res.J, parts["Ec"],
                          np.sqrt(np.maximum(parts["Vc"], 0)), real, roll.x_true[-1],
                          rule(real), [roll], hyp, Xu, theta, parts["logdet"],
                          opt_failed=res.n_failed)
        rollouts.append(roll)
        history.append(rec)
        log.info("trial %d: N=%d J=%.3f success=%s", k, len(X), res.J, rec.success)
        yield rec


def trials_to_success(records: Sequence[TrialRecord]) -> tuple[int | None, bool]:
    """First controlled trial that succeeded (None if none) and whether all later ones did."""
    ctrl = [r for r in records if r.trial > 0]
    first = next((r.trial for r in ctrl if r.success), None)
    stayed = first is not None and all(r.success for r in ctrl if r.trial >= first)
    return first, stayed
