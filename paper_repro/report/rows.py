"""Collecting the report's rows: one RunRow per run folder, read from the folders alone."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aepilco_sym.learning import trials_to_success
from aepilco_sym.runs import load_trials, read_run
from aepilco_sym.runs.evaluate import EVAL

from ..configs import METHODS, SYSTEMS, parse_method


@dataclass(frozen=True)
class RunRow:
    """One run folder's results; field order is runs.csv's column order (then the rest)."""

    system: str  # system name, a key of configs.SYSTEMS
    method: str  # method folder name, e.g. "aepilco-fixed" or "aepilco-fixed@0.05"
    seed: int  # the run's seed (shared across methods: comparisons are paired)
    alpha: float  # exploration weight alpha_0 from the config (alpha 'auto': the median of
    # the weights it chose); 0.0 for PILCO
    alpha_decay: float | None  # omega of the decaying schedule; None for a fixed alpha
    literal_sign: bool  # Eq. 12 as printed (+ alpha sum ln|Sigma|) instead of rewarding entropy
    budget: int  # controlled trials the config allows
    trials_done: int  # last finished trial
    complete: bool  # the run is over (LearnerConfig.finished)
    stopped_early: bool  # ended before the budget (stop_after_success)
    trials_to_success: int | None  # first successful controlled trial; None if none
    stayed_solved: bool  # every trial from the first success on succeeded too
    distance: float | None  # norm of predicted - real cost at the convergent trial
    time_total: float  # wall time (s) of the controlled trials up to the convergent one
    time_per_trial: float | None  # mean wall time (s) per controlled trial; None if none
    tail_cost: tuple[float, ...]  # per controlled trial: mean real cost of its last steps
    conv_pred: tuple[float, ...] | None  # predicted E[c_t] of the convergent trial
    conv_real: tuple[float, ...] | None  # real c_t of the convergent trial
    alpha_per_trial: tuple[float, ...]  # alpha used in each controlled trial
    spread: tuple[float, ...]  # per trial: mean predicted ln|Sigma_t| (what exploration acts on)
    sum_logdet: tuple[float, ...]  # per trial: sum_t ln|Sigma_t|, one of the two sums J weighs
    sum_pred_cost: tuple[float, ...]  # per trial: sum_t E[c_t], the other one
    search_end: tuple[str, ...]  # per trial: how the policy search ended (SEARCH_ENDS)
    search_evals: tuple[int, ...]  # per trial: objective evaluations of the policy search
    search_failed: tuple[int | None, ...]  # per trial: non-finite probes; None: not recorded
    final_eval: float | None = None  # share of start states the final policy solves
    # (eval.json of the last trial, aepilco eval); None: not evaluated
    cpu_per_trial: float | None = None  # mean CPU seconds per controlled trial (all threads);
    # None where a trial did not record it
    exploration: str = "paper"  # the term alpha weighs (LearnerConfig.exploration)
    sum_info: tuple[float, ...] = ()  # per trial: sum_t I_t (runs that recorded it)
    explore: tuple[float, ...] = ()  # per trial: J's exploration part, alpha x the term
    machines: tuple[str, ...] = ()  # processors it ran on (runs.folder.cpu_name); ()
    # where config.json predates the record (2026-12-20)


def collect(root: Path) -> list[RunRow]:
    """One row per run folder under root/<system>/<method>/seed<k>."""
    rows = []
    for system in SYSTEMS:
        for method in _methods_in(root / system):
            for run in sorted((root / system / method).glob("seed*")):
                # trials.jsonl alone: the repository keeps no .npz files
                recs = load_trials(run, arrays=False) if (run / "trials.jsonl").exists() else []
                if not recs:
                    continue
                saved = read_run(run)
                cfg = saved.config
                first, stayed = trials_to_success(recs)
                ctrl = [r for r in recs if r.trial > 0]
                conv = next((r for r in ctrl if r.trial == first), None)
                upto = [r for r in ctrl if first is None or r.trial <= first]
                tail = SYSTEMS[system].tail_steps
                rows.append(RunRow(
                    system=system, method=method, seed=cfg.seed,
                    alpha=_alpha(cfg, ctrl),
                    alpha_decay=cfg.alpha_decay, literal_sign=cfg.literal_sign,
                    budget=cfg.trials, trials_done=recs[-1].trial,
                    complete=cfg.finished(recs),
                    stopped_early=recs[-1].trial < cfg.trials,
                    trials_to_success=first, stayed_solved=stayed,
                    distance=(float(np.linalg.norm(conv.pred_cost - conv.real_cost))
                              if conv is not None else None),
                    time_total=float(sum(r.t_gp + r.t_opt + r.t_rollout for r in upto)),
                    time_per_trial=float(np.mean([r.t_gp + r.t_opt + r.t_rollout
                                                  for r in ctrl])) if ctrl else None,
                    tail_cost=tuple(float(np.mean(r.real_cost[-tail:])) for r in ctrl),
                    conv_pred=tuple(conv.pred_cost.tolist()) if conv is not None else None,
                    conv_real=tuple(conv.real_cost.tolist()) if conv is not None else None,
                    alpha_per_trial=tuple(r.alpha for r in ctrl),
                    spread=tuple(float(np.mean(r.pred_logdet)) for r in ctrl
                                 if r.pred_logdet is not None),
                    sum_logdet=tuple(float(np.sum(r.pred_logdet)) for r in ctrl
                                     if r.pred_logdet is not None),
                    sum_pred_cost=tuple(float(np.sum(r.pred_cost)) for r in ctrl),
                    search_end=tuple(search_end(r.opt_status) for r in ctrl),
                    search_evals=tuple(r.opt_evals for r in ctrl),
                    exploration=cfg.exploration,
                    sum_info=tuple(float(np.sum(r.pred_info)) for r in ctrl
                                   if r.pred_info is not None),
                    explore=tuple(_explore(r, cfg) for r in ctrl),
                    search_failed=tuple(r.opt_failed for r in ctrl),
                    final_eval=_final_eval(run, recs[-1].trial),
                    machines=saved.machines,
                    cpu_per_trial=(float(np.mean([r.t_cpu for r in ctrl]))
                                   if ctrl and all(r.t_cpu is not None for r in ctrl)
                                   else None),
                ))
    return rows


def _final_eval(run: Path, last: int) -> float | None:
    """The success share in the run's eval.json, if it evaluated the last trial."""
    try:
        ev = json.loads((run / EVAL).read_text())
    except (OSError, ValueError):
        return None
    return float(ev["success_rate"]) if ev.get("trial") == last else None


#: How one policy search ended, from the solver's status text (L-BFGS-B's words, IPOPT's, and
#: the BFGS searches' of learning/bfgs.py: "iteration limit", "stalled" (the progress rule,
#: counted as converged), "line search failed twice").
SEARCH_ENDS = ("iteration limit", "converged", "line search failed", "other")


def search_end(status: str) -> str:
    """Classify an optimiser status into one of SEARCH_ENDS."""
    s = status.upper()
    if "ITERATIONS REACHED" in s or "MAXIMUM_ITERATIONS" in s or s.startswith("ITERATION LIMIT"):
        return "iteration limit"
    if s.startswith("CONVERGENCE") or "SOLVE_SUCCEEDED" in s or "ACCEPTABLE" in s \
            or s.startswith("STALLED"):
        return "converged"
    if s.startswith("ABNORMAL") or "RESTORATION" in s or "ERROR_IN_STEP" in s \
            or s.startswith("LINE SEARCH FAILED"):
        return "line search failed"
    return "other"


def _methods_in(folder: Path) -> list[str]:
    """Method folders present: METHODS order first, then the alpha sweeps by alpha."""
    if not folder.is_dir():
        return []
    found = {d.name for d in folder.iterdir() if d.is_dir()}
    sweeps = []
    for name in found - set(METHODS):
        try:
            sweeps.append((parse_method(name), name))
        except ValueError:
            continue  # not a run folder of ours
    return [m for m in METHODS if m in found] + [n for (b, a), n in sorted(sweeps)]


def present_methods(rows: list[RunRow]) -> list[str]:
    """Methods in the order of their first row."""
    seen = []
    for r in rows:
        if r.method not in seen:
            seen.append(r.method)
    return seen


def _alpha(cfg, ctrl) -> float:
    """alpha_0 of a run: 0 for PILCO, the config's, or for 'auto' the median weight used."""
    if cfg.method != "aepilco":
        return 0.0
    if cfg.alpha_auto:
        return float(np.median([r.alpha for r in ctrl])) if ctrl else float("nan")
    return cfg.alpha


def _explore(rec, cfg) -> float:
    """J's exploration part in a trial: recorded since it was, else the paper's term
    (+-alpha sum_t ln|Sigma_t|) for runs saved before."""
    if rec.J_explore is not None:
        return float(rec.J_explore)
    if rec.pred_logdet is None or not rec.alpha:
        return 0.0
    return (1.0 if cfg.literal_sign else -1.0) * rec.alpha * float(np.sum(rec.pred_logdet))
