"""The ``aepilco`` command: ``aepilco run SYSTEM [...]`` and ``aepilco list``.

Bad input (unknown system, non-finite alpha, negative decay, a folder holding another run)
prints a message and exits with code 2 before anything is written.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from .learner import PAPER_ALPHA, LearnerConfig, TrialRecord, trials_to_success
from .problems import PROBLEMS, get_problem


def _finite(name):
    def parse(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number, got {text!r}")
        return v
    return parse


def _positive_int(name, lo=1):
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"{name} must be >= {lo}, got {v}")
        return v
    return parse


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="aepilco", description="PILCO / AEPILCO with exact "
                                 "symbolic derivatives")
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="learn a controller on one system")
    run.add_argument("system", help=f"one of: {', '.join(PROBLEMS)}")
    run.add_argument("--method", choices=("pilco", "aepilco"), default="pilco")
    run.add_argument("--alpha", type=_finite("--alpha"), default=None,
                     help="exploration weight (alpha_0 with --alpha-decay); default: the "
                     "paper's value for the system")
    run.add_argument("--alpha-decay", type=_finite("--alpha-decay"), default=None,
                     metavar="OMEGA", help="alpha_t = alpha_0 exp(-OMEGA t) (paper Eq. 20)")
    run.add_argument("--literal-sign", action="store_true",
                     help="use Eq. 12's printed sign (alpha > 0 penalises entropy)")
    run.add_argument("--trials", type=_positive_int("--trials"), default=10)
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--stop-after-success", type=_positive_int("--stop-after-success", 0),
                     default=None, metavar="K",
                     help="end the run K trials after the first solved one")
    run.add_argument("--optimizer", choices=("bfgs", "ipopt"), default="bfgs")
    run.add_argument("--max-iter", type=_positive_int("--max-iter"), default=150,
                     help="policy optimiser iterations per trial (default 150)")
    run.add_argument("--n-centres", type=_positive_int("--n-centres"), default=None)
    run.add_argument("--kernel", choices=("auto", "compiled", "graph"), default="auto")
    run.add_argument("--out", type=Path, default=None,
                     help="run folder (default runs/SYSTEM-METHOD-seedS); rerunning into it "
                     "continues after the last finished trial")
    run.add_argument("--resume", type=Path, default=None, metavar="DIR",
                     help="continue the run in DIR with its own settings (--trials may extend)")
    run.add_argument("--compiled", action="store_true",
                     help="optimise with the code-generated objective (compiled once per shape)")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    sub.add_parser("list", help="list the systems and their key settings")
    from . import codegen

    codegen.add_parser(sub)
    return ap


def _config_from_args(a, ap) -> LearnerConfig:
    if a.alpha_decay is not None and a.alpha_decay < 0:
        ap.error(f"--alpha-decay must be >= 0, got {a.alpha_decay}")
    if a.method == "pilco" and (a.alpha not in (None, 0.0) or a.alpha_decay is not None):
        ap.error("--alpha and --alpha-decay need --method aepilco")
    try:
        return LearnerConfig(problem=a.system, method=a.method, alpha=a.alpha,
                             alpha_decay=a.alpha_decay, literal_sign=a.literal_sign,
                             trials=a.trials, seed=a.seed, optimizer=a.optimizer,
                             max_iter=a.max_iter, n_centres=a.n_centres, kernel=a.kernel,
                             compiled=a.compiled, stop_after_success=a.stop_after_success)
    except ValueError as exc:
        ap.error(str(exc))


def _summary_line(rec: TrialRecord) -> str:
    if rec.trial == 0:
        return (f"random rollouts: {len(rec.rollouts)} x {len(rec.real_cost)} steps, "
                f"real sum c = {rec.real_cost.sum():.2f}")
    return (f"trial {rec.trial:2d} | N={rec.n_train:4d} alpha={rec.alpha:.3g} | "
            f"gp {rec.t_gp:5.1f}s opt {rec.t_opt:5.1f}s roll {rec.t_rollout:4.2f}s | "
            f"predicted {rec.pred_cost.sum():6.2f}"
            f" real {rec.real_cost.sum():6.2f} | {'SOLVED' if rec.success else 'not solved'}")


def cmd_list() -> int:
    print(f"{'system':22} {'state':28} {'U':>2} {'u_max':>10} {'dt':>5} {'H':>4} {'centres':>7} "
          f"{'M':>4} {'width':>6} {'paper alpha':>11}")
    for p in PROBLEMS.values():
        print(f"{p.name:22} {','.join(p.state_names):28} {p.n_actions:2d} "
              f"{','.join(f'{u:g}' for u in p.u_max):>10} {p.dt:5.2f} {p.horizon:4d} "
              f"{p.n_centres:7d} {p.n_inducing:4d} {','.join(f'{w:g}' for w in p.cost_widths):>6}"
              f" {PAPER_ALPHA.get(p.name, 0):11g}")
    return 0


def cmd_run(a, ap) -> int:
    import json

    from tqdm import tqdm

    from . import runio
    from .runner import run_to_folder

    if a.resume is not None:
        try:
            old = json.loads((a.resume / runio.CONFIG).read_text())["config"]
        except (OSError, ValueError, KeyError):
            ap.error(f"--resume {a.resume}: no aepilco run there (no readable config.json)")
        if old["problem"] != a.system:
            ap.error(f"--resume {a.resume} holds a {old['problem']} run, not {a.system}")
        old["trials"] = max(old["trials"], a.trials)
        config, out = LearnerConfig.from_dict(old), a.resume
    else:
        config = _config_from_args(a, ap)
        out = a.out or Path("runs") / f"{a.system}-{a.method}-seed{a.seed}"
    try:
        runio.check_run(out, config)  # run_to_folder writes the folder, under its lock
    except runio.RunFolderError as exc:
        ap.error(str(exc))
    history = runio.load_trials(out) if out.is_dir() else []
    problem = get_problem(config.problem)
    if history:
        print(f"{out}: resuming after trial {history[-1].trial}")
    print(f"{problem.name}: {config.method}, {config.trials} trials, seed {config.seed}, "
          f"optimizer {config.optimizer} ({config.max_iter} iterations), output {out}")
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
        records = run_to_folder(config, out, plots=not a.no_plots, progress=progress,
                                on_record=on_record)
    except runio.RunBusyError as exc:
        ap.error(str(exc))
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        done = runio.load_trials(out)
        print(f"\ninterrupted; {len(done) - 1} finished trials are saved in {out}; "
              "rerun the same command to continue", file=sys.stderr)
        return 130
    first, stayed = trials_to_success(records)
    interaction = sum(len(r.u) for rec in records for r in rec.rollouts) * problem.dt
    ctrl = [r for r in records if r.trial > 0]
    wall = np.mean([r.t_gp + r.t_opt + r.t_rollout for r in ctrl]) if ctrl else 0.0
    print(f"trials to success: {first if first else 'not reached'}"
          f"{' (stayed solved)' if stayed else ''}; interaction {interaction:.1f} s; "
          f"mean wall time per trial {wall:.1f} s")
    return 0


def main(argv=None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    if a.command == "list":
        return cmd_list()
    if a.command == "codegen":
        from . import codegen

        return codegen.run(a)
    if a.system not in PROBLEMS:
        ap.error(f"unknown system {a.system!r}; known systems: {', '.join(PROBLEMS)}")
    return cmd_run(a, ap)


if __name__ == "__main__":
    sys.exit(main())
