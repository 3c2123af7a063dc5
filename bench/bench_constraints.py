"""Safe policy search on the cart pole: IPOPT on the chance-constrained NLP against the BFGS
search with the same constraints as a penalty (learning/constrained.py, objective/constraints.py).

Usage:
    python bench/bench_constraints.py run [--limit 0.3] [--risk 0.05] [--seeds 0 1 ...]
        [--methods ipopt bfgs-wp] [--trials 10] [--random-rollouts 1]
        [--stop-after-success 2] [--stuck-trials 3] [--stuck-explore F] [--no-noisy-input]
        [--no-polish] [--start-mixture LAM] [--start-mixture-when solved|always|last]
        [--constraint-form step|smooth] [--mc-check N] [--mc-share Q] [--mc-margin M]
        [--minutes 60] [--eval-starts 100]
        [--out bench/results/constraints] [--no-commit]
    python bench/bench_constraints.py report [--out bench/results/constraints]
    python bench/bench_constraints.py prefix --from DIR --out DIR2 [--stuck-trials 0]
        [--stuck-explore F] [--polish]
    python bench/bench_constraints.py timing [--sizes 80 160]

``run``: for each seed in turn, each method in turn (one learning run at a time, one BLAS
thread and one GP-block thread, so seeds stay paired if the budget ends the grid):
``aepilco run cartpole --constraint x:-L:L --risk EPS --optimizer METHOD --seed S`` into
OUT/METHOD-seedS, runs the finished run's final policy from --eval-starts start states
(``aepilco eval``: eval.json), then git-commits that run's config.json, trials.jsonl and
eval.json with its trial_K.npz files (about 30 kB each on the cart pole), so that any of its
trials can be replayed (runs.replay) from a clone on another machine. A finished run is
skipped, an unfinished one resumes. No new run starts once ``--minutes`` of wall time have passed.

``report``: per run and per method, from trials.jsonl alone: trials to success, whether every
policy search ended at a point keeping every predicted bound, the real steps outside the
track in controlled trials (and in how many trials), the largest excursion, the mean
seconds per policy search (graph building included, as in the records' t_opt), the share of
real steps outside the predicted band mean +- z std (the model's calibration; nominal: the
risk; from the .npz for folders recorded before 2026-12-21), and from eval.json (``aepilco
eval RUN``) the start states out of 100 from which the final policy solves the task and from
which it leaves the track.

``prefix``: the other half of a paired comparison of the stuck rule: each run of DIR as a
new run in DIR2 with ``--stuck-trials`` K (default 0, off) and ``--stuck-explore`` F (default
off), holding DIR's trials before the first one the rule changed (runs/branch.py); ``run
--stuck-trials K [--stuck-explore F] --out DIR2`` with DIR's other settings continues them.
With ``--polish`` the other arm is DIR's settings with IPOPT's polish on (DIR ran without
it; give ``--stuck-trials`` DIR's value), from the first trial whose penalty point was outside
the bounds.
Needs DIR's .npz files (the machine that ran it).

``timing``: seconds per evaluation of each Function a constrained search calls (cart pole,
synthetic GP data of N points at fixed hyperparameters, H = 40, 100 centres, |x| <= 0.3):
J + dJ, the constraint values (one forward pass), IPOPT's derivatives for the 'step' (40
rows) and 'smooth' (1 row) forms, and the penalised J + rho P with its gradient; the first
call (which builds the Function) and the best of 3 after it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")
os.environ.setdefault("AEPILCO_THREADS", "1")

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from aepilco_sym.learning import LearnerConfig, trials_to_success  # noqa: E402
from aepilco_sym.learning.loop import STUCK_WORDS  # noqa: E402
from aepilco_sym.learning.records import band_exits  # noqa: E402
from aepilco_sym.objective.constraints import risk_z  # noqa: E402
from aepilco_sym.problems import CARTPOLE  # noqa: E402
from aepilco_sym.runs import folder, runner  # noqa: E402
from aepilco_sym.runs.branch import branch_run  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
KEPT = ("config.json", "trials.jsonl", "eval.json")


def config(method: str, seed: int, a) -> LearnerConfig:
    return LearnerConfig(seed=seed, optimizer=method, trials=a.trials,
                         stop_after_success=a.stop_after_success,
                         constraints=(("x", -a.limit, a.limit),), risk=a.risk,
                         penalty_weight=a.penalty_weight, n_random=a.random_rollouts,
                         stuck_trials=a.stuck_trials, stuck_explore=a.stuck_explore,
                         noisy_input=a.noisy_input,
                         # the defaults are what every folder before the option records,
                         # so they resume after the learner's default changed
                         start_mixture=a.start_mixture,
                         start_mixture_when=a.start_mixture_when,
                         constraint_form=a.constraint_form, feasible_polish=a.polish,
                         mc_check=a.mc_check, mc_share=a.mc_share, mc_margin=a.mc_margin)


def commit(out: Path) -> None:
    """git-commit the run's KEPT files and .npz only (other work in the tree is left alone)."""
    files = [str(out / f) for f in KEPT if (out / f).exists()]
    files += [str(f) for f in sorted(out.glob("trial_*.npz"))]  # forced past .gitignore
    rel = out.resolve().relative_to(ROOT)
    for cmd in (["git", "add", "-f", "--", *files],
                ["git", "commit", "-q", "-m", f"Constraint benchmark run {rel}", "--", *files]):
        proc = subprocess.run(cmd, cwd=ROOT, text=True, capture_output=True)
        if proc.returncode != 0 and "nothing to commit" not in proc.stdout + proc.stderr:
            print(f"{out}: git failed: {proc.stderr.strip() or proc.stdout.strip()}")
            return


def cmd_run(a) -> None:
    threadpool_limits(1)
    t0 = time.perf_counter()
    for seed in a.seeds:
        for method in a.methods:
            if time.perf_counter() - t0 > 60 * a.minutes:
                print(f"{a.minutes} minutes used; stopping before {method} seed {seed}")
                return
            out = a.out / f"{method}-seed{seed}"
            cfg = config(method, seed, a)
            done = folder.load_trials(out, arrays=False) if (out / folder.TRIALS).exists() \
                else []
            if done and cfg.finished(done):
                print(f"{out}: finished, skipped")
                continue
            t = time.perf_counter()
            try:
                recs = runner.run_to_folder(CARTPOLE, cfg, out, plots=False,
                                            eval_starts=a.eval_starts)
            except folder.RunFolderError as e:
                print(f"skipped: {e}", flush=True)
                continue
            print(f"{out}: {len(recs) - 1} trials in {time.perf_counter() - t:.0f} s; "
                  + row(recs)[1], flush=True)
            if a.commit:
                commit(out)


def cmd_prefix(a) -> None:
    """Each run of --from, as a new run in --out with --stuck-trials instead of its own,
    started from its trials before the first one the stuck rule changed (all of them where
    the rule never fired): `run --stuck-trials K --out OUT` then continues them."""
    for src in sorted(p for p in a.src.glob("*-seed*") if (p / folder.TRIALS).exists()):
        recs = folder.load_trials(src, arrays=False)
        if a.polish_on:  # the polish acts first where IPOPT started outside the bounds
            k = next((r.trial for r in recs if r.trial > 0 and r.opt_restored), len(recs))
        else:
            k = next((r.trial for r in recs if STUCK_WORDS in r.opt_status), len(recs))
        cfg = folder.read_run(src).config
        cfg = dataclasses.replace(cfg, stuck_trials=a.stuck_trials,
                                  stuck_explore=a.stuck_explore,
                                  feasible_polish=a.polish_on or cfg.feasible_polish)
        n = branch_run(src, a.out / src.name, k, cfg)
        print(f"{a.out / src.name}: trials 0-{n - 1} of {src.name}'s {len(recs)}")


def row(recs) -> tuple[str, str]:
    """(method-independent cells, a one-line summary) of one run's records."""
    ctrl = [r for r in recs if r.trial > 0]
    if not ctrl:  # a run that has only its random rollout so far
        return "| no controlled trial yet | | | | |", "no controlled trial yet"
    first, stayed = trials_to_success(recs)
    feas = [r.opt_feasible for r in ctrl]
    n_out = [int(np.sum(r.real_violations)) for r in ctrl]
    worst = max(float(np.max(r.real_violation_max)) for r in ctrl) if ctrl else 0.0
    t_opt = float(np.mean([r.t_opt for r in ctrl])) if ctrl else float("nan")
    cells = (f"| {'not in ' + str(ctrl[-1].trial) if first is None else first} "
             f"| {sum(bool(f) for f in feas)}/{len(feas)} "
             f"| {sum(n_out)} in {sum(n > 0 for n in n_out)} of {len(ctrl)} "
             f"| {worst:.3f} | {t_opt:.0f} |")
    line = (f"trials to success {first}{' (stayed)' if stayed else ''}; predicted bounds "
            f"kept {sum(bool(f) for f in feas)}/{len(feas)}; real steps outside {sum(n_out)} "
            f"in {sum(n > 0 for n in n_out)} trials (worst {worst:.3f} m); "
            f"{t_opt:.1f} s per search")
    return cells, line


def band_counts(out: Path, recs, cfg) -> tuple[int, int] | None:
    """(steps off the predicted band, controlled steps) of a run: from its records, or for a
    folder written before the records had them, from its .npz; None without either."""
    ctrl = [r for r in recs if r.trial > 0]
    if ctrl and any(r.real_band_exits is None for r in ctrl):
        try:
            ctrl = [r for r in folder.load_trials(out) if r.trial > 0]
        except folder.RunFolderError:
            return None
        cs, z = cfg.constraint_set(CARTPOLE), risk_z(cfg.risk)
        exits = [band_exits(cs, CARTPOLE, r.rollouts[0], r.pred_con_mean, r.pred_con_std, z)
                 for r in ctrl]
    else:
        exits = [r.real_band_exits for r in ctrl]
    return int(sum(np.sum(e) for e in exits)), CARTPOLE.horizon * len(ctrl)


def read_eval(out: Path) -> dict | None:
    """The run's eval.json (aepilco eval), None without one."""
    path = out / "eval.json"
    return json.loads(path.read_text()) if path.exists() else None


def eval_cell(ev: dict | None) -> str:
    """'S, L of N' from an eval.json: starts solved, starts that left the constraints."""
    if ev is None:
        return "not evaluated"
    return f"{ev['n_success']}, {ev.get('n_outside', '?')} of {ev['n_starts']}"


def cmd_report(a) -> None:
    runs = sorted(p for p in a.out.glob("*-seed*") if (p / folder.TRIALS).exists())
    if not runs:
        print(f"no runs in {a.out}")
        return
    print("| run | trials to success | searches keeping every predicted bound | real steps "
          "outside (controlled trials) | largest excursion (m) | s per search | real steps "
          "off the predicted band (nominal: the risk) | final policy from 100 start states: "
          "solved, left the track |")
    print("|---|---|---|---|---|---|---|---|")
    by_method: dict[str, list] = {}
    bands: dict[str, list] = {}
    evals: dict[str, list] = {}
    for out in runs:
        recs = folder.load_trials(out, arrays=False)
        cfg = folder.read_run(out).config
        band = band_counts(out, recs, cfg)
        ev = read_eval(out)
        if ev is not None and "n_outside" in ev:
            evals.setdefault(cfg.optimizer, []).append(100 * ev["n_outside"] / ev["n_starts"])
        if band is not None:
            bands.setdefault(cfg.optimizer, []).append(band)
        print(f"| {out.name} " + row(recs)[0]
              + (" n/a (no .npz) |" if band is None or not band[1]
                 else f" {100 * band[0] / band[1]:.1f}% ({cfg.risk * 100:g}%) |")
              + f" {eval_cell(ev)} |")
        if any(r.trial > 0 for r in recs):  # the summary counts runs with a controlled trial
            by_method.setdefault(cfg.optimizer, []).append(recs)
    print()
    for method, runs_m in by_method.items():
        firsts = [trials_to_success(r)[0] for r in runs_m]
        clean = sum(all(int(np.sum(x.real_violations)) == 0 for x in r if x.trial > 0)
                    for r in runs_m)
        clean_after = sum(all(int(np.sum(x.real_violations)) == 0 for x in r
                              if f is not None and x.trial >= f)
                          for r, f in zip(runs_m, firsts, strict=True) if f is not None)
        kept = sum(all(x.opt_feasible for x in r if x.trial > 0) for r in runs_m)
        solved = [f for f in firsts if f is not None]
        t = np.mean([x.t_opt for r in runs_m for x in r if x.trial > 0])
        print(f"{method}: {len(runs_m)} seeds; solved {len(solved)}"
              + (f" (median trials to success {np.median(solved):g})" if solved else "")
              + f"; every search feasible in {kept}; no real violation in any controlled "
              f"trial: {clean} seeds; none from the first success on: {clean_after} of "
              f"{len(solved)} solved; {t:.1f} s per policy search"
              + ("; real steps off the predicted band: {:.1f}%".format(
                  100 * sum(b[0] for b in bands[method]) / max(1, sum(b[1] for b in
                                                                   bands[method])))
                 if bands.get(method) else "")
              + (f"; final policies leave the track from a median {np.median(evals[method]):g}"
                 f"% of their start states ({len(evals[method])} evaluated)"
                 if evals.get(method) else ""))


def cmd_timing(a) -> None:
    sys.path.insert(0, str(ROOT / "tests"))  # tests/reference
    import aepilco_sym as ae

    from reference.synthetic import cartpole_gp_data

    threadpool_limits(1)
    print("threads 1; cart pole, H = 40, 100 centres, one constraint |x| <= 0.3")
    print(f"{'N':>5} {'Function':>22} {'first (s)':>10} {'best (s)':>9}")
    for N in a.sizes:
        X, Y, hyp = cartpole_gp_data(np.random.default_rng(0), N, angle_range=4.0)
        kw = {"log_hyp": hyp, "n_centres": 100, "constraints": (("x", -0.3, 0.3),)}
        step = ae.make_objective(CARTPOLE, X, Y, **kw)
        smooth = ae.make_objective(CARTPOLE, X, Y, **kw, constraint_form="smooth")
        th = step.initial_params()
        for name, obj, call in (("J + dJ", step, "value_and_grad"),
                                ("constraint values", step, "constraint_values"),
                                ("derivs, step", step, "constraint_derivs"),
                                ("derivs, smooth", smooth, "constraint_derivs"),
                                ("J + rho P, gradient", step, "merit")):
            args = (th, 100.0) if call == "merit" else (th,)
            times = [_timed(getattr(obj, call), args) for _ in range(4)]
            print(f"{N:5d} {name:>22} {times[0]:10.3f} {min(times[1:]):9.3f}", flush=True)


def _timed(f, args) -> float:
    t = time.perf_counter()
    f(*args)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    run = sub.add_parser("run")
    run.add_argument("--limit", type=float, default=0.3, help="track limit |x| <= L (m)")
    run.add_argument("--risk", type=float, default=0.05)
    run.add_argument("--penalty-weight", type=float, default=100.0)
    run.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    run.add_argument("--methods", nargs="+", default=["ipopt", "bfgs-wp"])
    run.add_argument("--trials", type=int, default=10)
    run.add_argument("--random-rollouts", type=int, default=1,
                     help="random rollouts before trial 1 (LearnerConfig.n_random)")
    run.add_argument("--stop-after-success", type=int, default=2)
    run.add_argument("--stuck-trials", type=int, default=LearnerConfig.stuck_trials,
                     help="the stuck rule's window (LearnerConfig.stuck_trials; 0: off, as "
                     "before 2026-12-20 for IPOPT)")
    run.add_argument("--no-noisy-input", dest="noisy_input", action="store_false",
                     help="predict the policy on the latent state (LearnerConfig.noisy_input "
                     "off, as in the grids before 2026-12-17)")
    run.add_argument("--no-polish", dest="polish", action="store_false",
                     help="IPOPT restores a penalty point outside the bounds itself "
                     "(LearnerConfig.feasible_polish off, as before 2026-12-21)")
    run.add_argument("--start-mixture", type=float, default=0.0, metavar="LAM",
                     help="every start component keeps the bounds (LearnerConfig."
                     "start_mixture; 0: the one Gaussian, as before 2026-12-22)")
    run.add_argument("--start-mixture-when", choices=("solved", "always", "last"),
                     default="solved")
    run.add_argument("--constraint-form", choices=("step", "smooth"), default="step")
    run.add_argument("--mc-check", type=int, default=0, metavar="N",
                     help="the post-search Monte Carlo check with N GP rollouts (0: off)")
    run.add_argument("--mc-share", type=float, default=0.01, metavar="Q")
    run.add_argument("--mc-margin", type=float, default=None, metavar="M",
                     help="the check's J guard (LearnerConfig.mc_margin; default: none, as "
                     "before 2026-12-21)")
    run.add_argument("--minutes", type=float, default=60.0)
    run.add_argument("--eval-starts", type=int, default=100,
                     help="a finished run's final policy is run from this many start states "
                          "(aepilco eval: eval.json; 0: not)")
    for p in (run, prefix := sub.add_parser("prefix")):
        p.add_argument("--stuck-explore", type=float, default=None, metavar="F",
                       help="a stuck run explores (information gain, alpha 'auto' at fraction "
                       "F) instead of starting afresh (LearnerConfig.stuck_explore)")
    run.add_argument("--no-commit", dest="commit", action="store_false")
    for p in (run, sub.add_parser("report")):
        p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "constraints")
    prefix.add_argument("--from", dest="src", type=Path, required=True)
    prefix.add_argument("--out", type=Path, required=True)
    prefix.add_argument("--stuck-trials", type=int, default=0)
    prefix.add_argument("--polish", dest="polish_on", action="store_true",
                        help="the other arm turns IPOPT's polish on (DIR ran without it), "
                        "from the first trial whose penalty point was outside the bounds")
    timing = sub.add_parser("timing")
    timing.add_argument("--sizes", type=int, nargs="+", default=[80, 160])
    a = ap.parse_args()
    {"run": cmd_run, "report": cmd_report, "prefix": cmd_prefix, "timing": cmd_timing}[a.cmd](a)


if __name__ == "__main__":
    sys.exit(main())
