"""``aepilco run SYSTEM [...]`` (learn, into a resumable run folder) and ``aepilco list``."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..learning.config import METHODS, LearnerConfig
from ..learning.optimizer import METHODS as OPTIMIZERS
from ..learning.records import TrialRecord, handover_trial, trials_to_success
from ..objective.constraints import CONSTRAINT_FORMS
from ..objective.numeric import RUNTIME_BACKENDS
from ..objective.terms import EXPLORATION_MODES
from ..policy.make import POLICY_KINDS
from ..problems import PROBLEMS, load_problem
from ..runs import folder
from ..runs.evaluate import EVAL
from ..runs.runner import run_to_folder
from .args import at_least_zero, constraint_spec, finite, int_at_least, risk, share, unit_open
from .env import env_source

#: Options a resumed run may change: they only say when the run ends.
RESUMABLE = ("trials", "stop_after_success")
#: Options that are LearnerConfig fields of the same name (defaults: LearnerConfig's).
SETTINGS = ("method", "alpha", "alpha_decay", "literal_sign", "exploration", "auto_fraction",
            "trials", "n_random", "seed",
            "stop_after_success", "optimizer", "max_iter", "budget_ramp", "stall_window",
            "stall_tol", "policy", "n_centres", "backend", "c_objective", "gp_stop_window",
            "gp_stop_rtol", "fitc_ramp",
            "constraints", "risk", "constraint_form", "penalty_weight", "fresh_start",
            "stuck_trials", "stuck_rtol", "stuck_explore", "stuck_explore_once",
            "noisy_input", "start_mixture", "start_mixture_when", "feasible_polish",
            "mc_check", "mc_share", "mc_margin")
SYSTEM_HELP = (f"a built-in system ({', '.join(PROBLEMS)}), or your own Problem as "
               "FILE.py:NAME or module:NAME (with --env: the Problem of a foreign "
               "environment; none for aepilco's own)")


def _alpha(text: str):
    """--alpha: a finite number or 'auto'."""
    return "auto" if text == "auto" else finite("--alpha")(text)


def add_parser(sub) -> argparse.ArgumentParser:
    run = sub.add_parser("run", help="learn a controller on one system")
    run.add_argument("system", nargs="?", help=SYSTEM_HELP + " (not needed with --resume)")
    run.add_argument("--env", default=None, metavar="ID",
                     help="learn through this Gymnasium environment instead of the built-in "
                     "plant (needs gymnasium: pip install 'aepilco-sym[gym]'): one of "
                     "aepilco's own (aepilco/CartPoleSwingUp-v0, ...) or any registered id, "
                     "module:id included, with SYSTEM stating its Problem")
    # option defaults are None: LearnerConfig's defaults apply, and --resume can tell what
    # was given
    run.add_argument("--method", choices=METHODS, help="default pilco")
    run.add_argument("--alpha", type=_alpha, default=None,
                     help="exploration weight (alpha_0 with --alpha-decay), or 'auto' (set "
                     "each trial; --exploration normalised or info-gain); default: the "
                     "system's default_alpha (the paper's value for the built-in systems)")
    run.add_argument("--exploration", choices=EXPLORATION_MODES,
                     help="the term alpha weights: paper (Eq. 12, the default), normalised "
                     "(per step and state dimension) or info-gain (the model's expected "
                     "information gain)")
    run.add_argument("--auto-fraction", type=finite("--auto-fraction"), metavar="F",
                     help="--alpha auto: the term's worth at the start policy as a fraction "
                     "of its expected cost (default 0.1)")
    run.add_argument("--alpha-decay", type=finite("--alpha-decay"), default=None,
                     metavar="OMEGA", help="alpha_t = alpha_0 exp(-OMEGA t) (paper Eq. 20)")
    run.add_argument("--literal-sign", action="store_true", default=None,
                     help="use Eq. 12's printed sign (alpha > 0 penalises entropy)")
    run.add_argument("--trials", type=int_at_least("--trials"), default=None,
                     help="controlled trials (default 10)")
    run.add_argument("--random-rollouts", dest="n_random", type=int_at_least(
                         "--random-rollouts"), default=None, metavar="K",
                     help="rollouts with random actions before trial 1 (default 1)")
    run.add_argument("--seed", type=int_at_least("--seed", 0), help="default 0")
    run.add_argument("--stop-after-success", type=int_at_least("--stop-after-success", 0),
                     default=None, metavar="K",
                     help="end the run K trials after the first solved one")
    run.add_argument("--optimizer", choices=OPTIMIZERS,
                     help="policy search: bfgs-wp (full BFGS, Wolfe-Powell line search; the "
                     "default), bfgs-wp-orig (the original package's own BFGS search), "
                     "lbfgsb (scipy L-BFGS-B) or ipopt")
    run.add_argument("--max-iter", type=int_at_least("--max-iter"),
                     help="policy search budget per trial in line searches (default 150); "
                     "the cap with --stall-window")
    run.add_argument("--budget-ramp", type=int_at_least("--budget-ramp"), metavar="K",
                     help="grow the budget: trial k gets ceil(max_iter k / K) line searches "
                     "until trial K (default: the whole budget from trial 1)")
    run.add_argument("--stall-window", type=int_at_least("--stall-window"), metavar="W",
                     help="bfgs-wp(-orig): end a search once W line searches lowered J by "
                     "less than "
                     "--stall-tol (relative)")
    run.add_argument("--stall-tol", type=finite("--stall-tol"), metavar="TOL",
                     help="default 1e-3")
    run.add_argument("--no-fresh-start", dest="fresh_start", action="store_false",
                     default=None,
                     help="keep a search that lowered J not at all (default: search again "
                     "from a fresh draw of the initial policy and keep the lower J)")
    run.add_argument("--stuck-trials", type=int_at_least("--stuck-trials", 0), metavar="K",
                     help="once K trials in a row failed and each lowered J by less than "
                     "--stuck-rtol, every further search also starts from a fresh draw of the "
                     "initial policy and the lower J is kept (default 3; 0: off)")
    run.add_argument("--stuck-rtol", type=finite("--stuck-rtol"), metavar="TOL",
                     help="default 1e-2 (relative decrease of J per search)")
    run.add_argument("--stuck-explore", type=finite("--stuck-explore"), metavar="F",
                     help="PILCO: once the run is stuck, search on J plus the "
                     "information-gain term (alpha 'auto' at fraction F) until the first "
                     "success, instead of fresh starts (default: off)")
    run.add_argument("--stuck-explore-once", action="store_true", default=None,
                     help="with --stuck-explore: explore in every other trial while the run "
                     "is stuck, exploiting in between")
    run.add_argument("--no-noisy-input", dest="noisy_input", action="store_false",
                     default=None,
                     help="predict the policy on the latent state, as the original package "
                     "(default: on noisy observations, the GP's noise variance / 2 per state "
                     "added to its input distribution, so that policies which amplify sensor "
                     "noise cost more)")
    run.add_argument("--noisy-input", dest="noisy_input", action="store_true", default=None,
                     help=argparse.SUPPRESS)  # the default now; commands written before run
    run.add_argument("--start-mixture", type=share, metavar="LAM",
                     help="search on J averaged over 2 D + 1 Gaussians that together are the "
                     "start distribution, LAM of its variance in their spread (e.g. 0.5), so "
                     "the search sees the start states the policy fails from; costs 2 D + 1 "
                     "times as much per evaluation (default 0.5 without chance constraints, "
                     "off with them; 0: off)")
    run.add_argument("--start-mixture-when", choices=("solved", "always", "last"),
                     help="when the start mixture applies: from the trial after the first "
                     "success, in every trial, or in the last trial of a run that has "
                     "succeeded (default), whose policy the run hands over")
    run.add_argument("--gp-stop-window", type=int_at_least("--gp-stop-window"), metavar="W",
                     help="GP training: end a fit once W L-BFGS-B iterations lowered its "
                     "objective by less than --gp-stop-rtol (relative); default: run every "
                     "iteration (300 full GP, 100 FITC)")
    run.add_argument("--gp-stop-rtol", type=finite("--gp-stop-rtol"), metavar="TOL",
                     help="default 1e-3")
    run.add_argument("--no-fitc-ramp", dest="fitc_ramp", action="store_false", default=None,
                     help="GP training: 100 FITC iterations at every N (default: capped by "
                     "the share of points the inducing inputs leave out, ceil(100 (N - M) / "
                     "M), so that the first sparse fits cost about what the full GP did)")
    run.add_argument("--fitc-ramp", dest="fitc_ramp", action="store_true", default=None,
                     help=argparse.SUPPRESS)  # the default now; commands written before run
    run.add_argument("--policy", choices=POLICY_KINDS, help="default rbf")
    run.add_argument("--n-centres", type=int_at_least("--n-centres"), default=None)
    run.add_argument("--backend", choices=RUNTIME_BACKENDS,
                     help="where the N-sized moment-matching work runs (auto: compiled C "
                     "if a compiler is on PATH, else the pure CasADi graph)")
    run.add_argument("--c-objective", action="store_true", default=None,
                     help="optimise with the code-generated C objective (compiled once per "
                     "shape); same numbers")
    run.add_argument("--constraint", dest="constraints", type=constraint_spec,
                     action="append", metavar="STATE:LO:HI",
                     help="keep the predicted STATE (a state name or index) within [LO, HI] "
                     "with probability >= 1 - RISK at every step (repeatable); default: the "
                     "system's own constraints, if any")
    run.add_argument("--risk", type=risk, metavar="EPS",
                     help="per-step risk of leaving the bounds, in (0, 0.5) (default 0.05: "
                     "mean +- 1.96 std inside)")
    run.add_argument("--constraint-form", choices=CONSTRAINT_FORMS,
                     help="ipopt's constraint rows: step (every step's margin, the default), "
                     "smooth (a soft minimum over the horizon per constraint: conservative, "
                     "cheaper) or cdf (the soft minimum of 1 - P(outside) / RISK, the exact "
                     "Gaussian probability; with --start-mixture the mixture's)")
    run.add_argument("--penalty-weight", type=finite("--penalty-weight"), metavar="RHO",
                     help="the BFGS searches: weight of the constraint penalty (default 100; "
                     "ipopt takes them as constraints)")
    run.add_argument("--no-polish", dest="feasible_polish", action="store_false",
                     default=None,
                     help="ipopt: restore a penalty-search point outside the bounds by IPOPT "
                     "itself (default: first carry it inside by penalty searches with a "
                     "growing weight)")
    run.add_argument("--mc-check", type=int_at_least("--mc-check", 0), metavar="N",
                     help="with constraints: after each search, run its policy N times "
                     "through the GP model and search again with a 4x smaller risk (up to 3 "
                     "times) while more than --mc-share of them leave a bound (default 0: "
                     "off; 1000 resolves a share of 0.01)")
    run.add_argument("--mc-share", type=unit_open("--mc-share"), metavar="Q",
                     help="--mc-check: the share of the GP rollouts allowed to leave a bound "
                     "(default 0.01)")
    run.add_argument("--mc-margin", type=at_least_zero("--mc-margin"), metavar="M",
                     help="--mc-check: reject a re-search whose J exceeds the first search's "
                     "by more than M H, and stop tightening (default 0.15; a step's cost is "
                     "at most 1, so 1 turns this off for PILCO)")
    run.add_argument("--out", type=Path, default=None,
                     help="run folder (default runs/SYSTEM-METHOD-seedS); rerunning into it "
                     "continues after the last finished trial")
    run.add_argument("--resume", type=Path, default=None, metavar="DIR",
                     help="continue the run in DIR with its own settings (--trials and "
                     "--stop-after-success may change when it ends)")
    run.add_argument("--eval-starts", type=int_at_least("--eval-starts", 0), default=100,
                     metavar="N", help="when the run is finished, run its final policy from "
                     "N start states and report the share it solves (default 100; 0: skip)")
    run.add_argument("--no-plots", action="store_true", help="skip the figures")
    return run


def _option(setting: str) -> str:
    """The option name of a setting (--constraint is repeated into 'constraints')."""
    named = {"constraints": "constraint", "n_random": "random-rollouts",
             "fresh_start": "no-fresh-start", "noisy_input": "no-noisy-input",
             "fitc_ramp": "no-fitc-ramp", "feasible_polish": "no-polish"}
    return named.get(setting, setting.replace("_", "-"))


def _given(a, name: str) -> bool:
    """Whether option ``name`` was given (every setting's default is None; 0 and False
    count)."""
    return getattr(a, name) is not None


def _new_run(a, ap):
    """(problem, config, out, env id, rollout source) of a new run (or of one to continue
    in --out)."""
    if a.system is None and a.env is None:
        ap.error("run: give a system (or --env ID, or --resume DIR)")
    collect = None
    try:
        config = LearnerConfig(**{k: getattr(a, k) for k in SETTINGS if _given(a, k)})
        problem = load_problem(a.system) if a.system else None
        if a.env is not None:
            problem, collect = env_source(a.env, problem)
        config.alpha_0(problem.default_alpha)
        cons = config.constraint_set(problem)
    except ValueError as exc:
        ap.error(str(exc))
    if collect is None and problem.ode is None:
        ap.error(f"system {problem.name!r} has no ODE (ode=None), so the built-in plant "
                 f"cannot run it; learn it through its environment: aepilco run --env ID "
                 f"{a.system}")
    tag = ("" if a.env is None else "-env") + ("" if cons is None else "-constrained")
    out = a.out or Path("runs") / f"{problem.name}{tag}-{config.method}-seed{config.seed}"
    return problem, config, out, a.env, collect


def _resumed_run(a, ap):
    """The folder's own system and settings; only RESUMABLE options may be given."""
    given = [k for k in (*SETTINGS, "out", "env") if k not in RESUMABLE and _given(a, k)]
    if given:
        ap.error("--resume continues the run with its own settings; only --trials and "
                 f"--stop-after-success may be given, not --{_option(given[0])}")
    collect = None
    try:
        saved = folder.read_run(a.resume)
        problem = load_problem(a.system) if a.system else saved.load_problem()
        if saved.env is not None:  # the environment it learnt through, made again
            problem, collect = env_source(saved.env, problem)
    except (folder.RunFolderError, ValueError) as exc:
        ap.error(f"--resume {a.resume}: {exc}")
    if problem.name != saved.problem:
        ap.error(f"--resume {a.resume} holds a {saved.problem} run, not {problem.name}")
    changes = {k: getattr(a, k) for k in RESUMABLE if _given(a, k)}
    return problem, dataclasses.replace(saved.config, **changes), a.resume, saved.env, collect


def _summary_line(rec: TrialRecord) -> str:
    if rec.trial == 0:
        return (f"random rollouts: {len(rec.rollouts)} x {len(rec.real_cost)} steps, "
                f"real sum c = {rec.real_cost.sum():.2f}")
    return (f"trial {rec.trial:2d} | N={rec.n_train:4d} alpha={rec.alpha:.3g} | "
            f"gp {rec.t_gp:5.1f}s opt {rec.t_opt:5.1f}s roll {rec.t_rollout:4.2f}s | "
            f"predicted {rec.pred_cost.sum():6.2f}"
            + (f" explore {rec.J_explore:+.2f}" if rec.alpha and rec.J_explore is not None
               else "")
            + f" real {rec.real_cost.sum():6.2f} | {'SOLVED' if rec.success else 'not solved'}"
            + _constraint_text(rec))


def _constraint_text(rec: TrialRecord) -> str:
    """' | margin M, outside K, off band B[, MC Q at EPS]' of a constrained trial: the smallest
    predicted margin, the real steps outside the bounds, those outside the predicted band (the
    model's calibration, records.band_exits) and with --mc-check the GP rollouts' share
    outside at the per-step risk kept; '' otherwise."""
    if rec.real_violations is None:
        return ""
    margin = "" if rec.pred_margin is None else f"margin {np.min(rec.pred_margin):+.3f}, "
    band = "" if rec.real_band_exits is None else \
        f", off band {int(np.sum(rec.real_band_exits))}"
    mc = "" if rec.mc_outside is None else f", MC {rec.mc_outside:.3f} at {rec.mc_risk:.3g}"
    return f" | {margin}outside {int(np.sum(rec.real_violations))}{band}{mc}"


def final_summary(records: list[TrialRecord], dt: float) -> str:
    """Trials to success, the interaction time up to it and in the whole run, wall time."""
    first, stayed = trials_to_success(records)

    def seconds(recs):
        return sum(len(r.u) for rec in recs for r in rec.rollouts) * dt

    ctrl = [r for r in records if r.trial > 0]
    wall = np.mean([r.t_gp + r.t_opt + r.t_rollout for r in ctrl]) if ctrl else 0.0
    if first is None:
        head = f"trials to success: not reached; interaction {seconds(records):.1f} s"
    else:
        head = (f"trials to success: {first}{' (stayed solved)' if stayed else ''}; "
                f"interaction to success {seconds([r for r in records if r.trial <= first]):.1f}"
                f" s (whole run {seconds(records):.1f} s)")
    note = ""
    if ctrl and getattr(ctrl[0], "real_violations", None) is not None:
        n_out = sum(int(np.sum(r.real_violations)) for r in ctrl)
        bad = sum(int(np.sum(r.real_violations) > 0) for r in ctrl)
        note = (f"; real steps outside the constraints: {n_out} in {bad} of {len(ctrl)} "
                "controlled trials")
    return f"{head}; mean wall time per trial {wall:.1f} s{note}"


def cmd_run(a, ap) -> int:
    problem, config, out, env_id, collect = (_resumed_run(a, ap) if a.resume is not None
                                             else _new_run(a, ap))
    try:
        folder.check_run(out, problem, config, env_id)  # run_to_folder writes it, locked
    except folder.RunFolderError as exc:
        ap.error(str(exc))
    history = folder.load_trials(out) if out.is_dir() else []
    if history:
        print(f"{out}: resuming after trial {history[-1].trial}")
    through = "" if env_id is None else f" through {env_id}"
    print(f"{problem.name}{through}: {config.method}, {config.trials} trials, seed "
          f"{config.seed}, optimizer {config.optimizer} ({config.max_iter} iterations"
          f"{'' if config.budget_ramp is None else f', reached at trial {config.budget_ramp}'}), "
          f"output {out}")
    bar = None

    def progress(trial, n_eval, best):
        nonlocal bar
        if bar is None:
            # disable=None: a live bar on a terminal, silent in logs and CI
            bar = tqdm(desc=f"trial {trial} policy", unit="eval", leave=False,
                       dynamic_ncols=True, disable=None)
        bar.n = n_eval
        bar.set_postfix(J=f"{best:.3f}", refresh=True)

    def on_record(rec):
        nonlocal bar
        if bar is not None:
            bar.close()
            bar = None
        tqdm.write(_summary_line(rec))

    try:
        records = run_to_folder(problem, config, out, plots=not a.no_plots, progress=progress,
                                on_record=on_record, eval_starts=a.eval_starts,
                                collect=collect, env_id=env_id)
    except folder.RunFolderError as exc:  # busy, or the folder cannot be created
        ap.error(str(exc))
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        done = folder.load_trials(out) if (out / folder.TRIALS).exists() else []
        print(f"\ninterrupted; {max(len(done) - 1, 0)} finished trials are saved in {out}; "
              "rerun the same command to continue", file=sys.stderr)
        return 130
    print(final_summary(records, problem.dt))
    ev = folder_eval(out, records)
    if ev is not None:
        which = ("the final policy" if ev["trial"] == records[-1].trial else
                 f"the policy the run hands over (trial {ev['trial']}, its last success)")
        print(f"{which} succeeds from {ev['n_success']} of {ev['n_starts']} start "
              f"states ({100 * ev['success_rate']:.0f}%; aepilco eval {out} repeats it)")
    return 0


def folder_eval(out: Path, records) -> dict | None:
    """The run folder's evaluation (eval.json) if it is of the policy the run hands over."""
    try:
        ev = json.loads((out / EVAL).read_text())
    except (OSError, ValueError):
        return None
    return ev if ev.get("trial") == handover_trial(records) else None


def cmd_list() -> int:
    print(f"{'system':22} {'state':28} {'U':>2} {'u_max':>10} {'dt':>5} {'H':>4} {'centres':>7} "
          f"{'M_u':>4} {'width':>6} {'alpha':>7}")
    for p in PROBLEMS.values():
        alpha = "-" if p.default_alpha is None else f"{p.default_alpha:g}"
        print(f"{p.name:22} {','.join(p.state_names):28} {p.n_actions:2d} "
              f"{','.join(f'{u:g}' for u in p.u_max):>10} {p.dt:5.2f} {p.horizon:4d} "
              f"{p.n_centres:7d} {p.n_inducing:4d} {','.join(f'{w:g}' for w in p.cost_widths):>6}"
              f" {alpha:>7}")
    print("\nM_u: inducing inputs of the sparse GP (used once N exceeds it); alpha: the default "
          "exploration weight of --method aepilco (paper section 4.3).\nYour own system: "
          "aepilco run FILE.py:NAME (README, 'Your own system').")
    return 0
