"""What a learning run produces: one ``TrialRecord`` per finished trial, what counts as a
trial's success (``SuccessRule``), and the run's trials to success read off them."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from ..plant import Rollout
from ..util.validate import integer


@dataclass(frozen=True)
class SuccessRule:
    """A trial succeeds when the real (noise-free) cost is below ``threshold`` at each of the
    last ``hold_steps`` steps of its rollout (the paper: reach the target, hold >= 10 steps)."""

    threshold: float = 0.1
    hold_steps: int = 10

    def __post_init__(self):
        if not (math.isfinite(self.threshold) and self.threshold > 0):
            raise ValueError(f"success threshold must be a positive number, got {self.threshold}")
        integer(self.hold_steps, "hold_steps")

    def __call__(self, real_cost: np.ndarray) -> bool:
        tail = np.asarray(real_cost)[-self.hold_steps:]
        return bool(len(tail) == self.hold_steps and np.all(tail < self.threshold))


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
    gp_evals: int | None = None  # objective evaluations of this trial's GP training
    t_cpu: float | None = None  # CPU seconds of the whole trial, all threads of the process
    # (where runs share the cores, t_gp + t_opt + t_rollout overstates the trial's work)
    # (None in this and the fields below: not recorded, runs saved before the field existed)
    exploration: str | None = None  # the term alpha weighted (objective/terms.py)
    J_cost: float | None = None  # J's two parts at the policy kept: sum_t E[c_t] ...
    J_explore: float | None = None  # ... and the weighted exploration term (J = sum of both)
    pred_info: np.ndarray | None = None  # (H,) predicted information gain I_t, t = 1..H
    start_mixture: float | None = None  # the search's start mixture share lam (0: none)
    # chance constraints (objective/constraints.py), ncon of them; None: unconstrained run
    pred_margin: np.ndarray | None = None  # (ncon, H) predicted margin m_jt (>= 0: bounds kept)
    pred_con_mean: np.ndarray | None = None  # (ncon, H) predicted mean of each constrained s_t
    pred_con_std: np.ndarray | None = None  # (ncon, H) its predicted std
    penalty: float | None = None  # P = sum h(max(0, -g)) at the policy kept (unweighted)
    opt_feasible: bool | None = None  # the search's point keeps every predicted bound
    opt_restored: bool | None = None  # IPOPT: its start (the penalty point) was infeasible
    real_violations: np.ndarray | None = None  # (ncon,) steps t = 1..H of the trial's rollouts
    # with the true state outside the bounds (all rollouts of the trial summed)
    real_violation_max: np.ndarray | None = None  # (ncon,) the largest distance outside, 0 if
    # none, in the constrained quantity's units
    real_band_exits: np.ndarray | None = None  # (ncon,) steps t = 1..H whose true s_t left
    # the predicted band mean_t +- z std_t (band_exits): about risk H if the model is calibrated
    mc_outside: float | None = None  # LearnerConfig.mc_check: the kept policy's share of
    # rollouts through the GP leaving a bound (learning/mc_check.py); None without the check
    mc_risk: float | None = None  # the per-step risk of the search that found it

    def summary(self) -> dict:
        """JSON-friendly scalars and the (H,) vectors (no rollouts, GP or policy): one line of
        trials.jsonl, which is all the report needs."""
        out = {k: v for k, v in asdict(self).items()
               if k not in ("rollouts", "hyp", "Xu", "theta")}
        return {k: _jsonable(v) for k, v in out.items()}


def _jsonable(v):
    """numpy arrays to (nested) lists and NaN to None, so the JSON is strict."""
    if isinstance(v, np.ndarray) and v.ndim > 1:
        return [_jsonable(row) for row in v]
    if isinstance(v, np.ndarray) and np.issubdtype(v.dtype, np.integer):
        return [int(x) for x in v]
    if isinstance(v, np.ndarray):
        return [None if not np.isfinite(x) else float(x) for x in v.ravel()]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def rollout_violations(constraints, problem, rollouts) -> tuple[np.ndarray, np.ndarray]:
    """Real violations of ``constraints`` (problems.ConstraintSet) in ``rollouts``: the count
    of steps t = 1..H with the true state outside the bounds (ncon,) and the largest distance
    outside (ncon,), over all rollouts."""
    v = np.concatenate([constraints.violations(problem.augment(r.x_true[1:]))
                        for r in rollouts])  # (steps, ncon)
    return (v > 0).sum(axis=0).astype(np.int64), v.max(axis=0)


def band_exits(constraints, problem, rollout, mean: np.ndarray, std: np.ndarray,
               z: float) -> np.ndarray:
    """The chance constraint's calibration check: the steps t = 1..H at which the true s_t of
    ``rollout`` lies outside the predicted band mean_t +- z std_t (mean, std (ncon, H) as in
    pred_con_mean / pred_con_std), (ncon,). Were the moment-matched Gaussian right, each step
    would leave it with probability risk (objective/constraints.py: z = Phi^-1(1 - risk/2))."""
    s = constraints.values(problem.augment(rollout.x_true[1:]))  # (H, ncon)
    return (np.abs(s - mean.T) > z * std.T).sum(axis=0).astype(np.int64)


def trials_to_success(records: Sequence[TrialRecord]) -> tuple[int | None, bool]:
    """First controlled trial that succeeded (None if none) and whether all later ones did."""
    ctrl = [r for r in records if r.trial > 0]
    first = next((r.trial for r in ctrl if r.success), None)
    stayed = first is not None and all(r.success for r in ctrl if r.trial >= first)
    return first, stayed


def handover_trial(records: Sequence[TrialRecord]) -> int | None:
    """The trial whose policy a run hands over (eval, export, codegen, the Gymnasium policy):
    its latest controlled trial that succeeded on the real system, else its latest controlled
    trial; None without one. A run that relapses in its last trial hands over the policy that
    last worked, not the one just seen to fail."""
    ctrl = [r for r in records if r.trial > 0]  # each ran a learned policy
    good = [r.trial for r in ctrl if r.success]
    return good[-1] if good else (ctrl[-1].trial if ctrl else None)
