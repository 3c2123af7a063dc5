"""Run the reproduction grid: systems x methods x seeds, one learner run (run folder) each.

    python -m paper_repro.run [--systems S ...] [--methods M ...] [--fig3]
                              [--seeds N | --seed-list K ...] [--variant V] [--quick] [--workers K]
                              [--scheduler tcp://HOST:PORT] [--out DIR] [--no-commit]
                              [--checkpoint]

Seeds are shared across methods, so comparisons are paired. Finished runs are skipped and
unfinished ones resume (each run folder is resumable). Runs go to local processes by default
(--workers) or, unchanged, to a Dask distributed cluster (--scheduler). --fig3 adds the
alpha sweep of the paper's Figure 3 (runs named aepilco-fixed@alpha). Each finished run's
config.json, trials.jsonl and eval.json are committed to git at once (unless --no-commit or
the output is outside a work tree): the report regenerates from those files alone, and the
.npz files (rollouts, GP, policy) stay on the machine (.gitignore). --checkpoint commits a
running run's trials with their .npz as they finish, so a run longer than a machine is kept
resumes from a clone (python -m paper_repro.run with the same arguments).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from aepilco_sym.native import block_threads
from aepilco_sym.runs import load_trials, run_task
from aepilco_sym.runs.folder import trial_npz

from .configs import METHODS, SYSTEMS, VARIANTS, fig3_methods, make_config, parse_method

DEFAULT_OUT = Path(__file__).parent / "runs"


@dataclass(frozen=True)
class Task:
    system: str
    method: str
    seed: int
    variant: str
    quick: bool
    out: Path

    def config(self):
        return make_config(self.system, self.method, self.seed, variant=self.variant,
                           quick=self.quick)

    def trial_marks(self) -> list:
        """The finished trials, from trials.jsonl alone."""
        return load_trials(self.out, arrays=False) if (self.out / "trials.jsonl").exists() \
            else []

    def done(self) -> bool:
        return self.config().finished(self.trial_marks())


def make_tasks(systems, methods, seeds, variant="paper", quick=False, out=DEFAULT_OUT,
               fig3=False):
    """One Task per system x seed x method; ``fig3`` adds each system's Figure 3 alphas."""
    root = Path(out) / ("quick" if quick else variant)
    per = {s: list(methods) + [m for m in (fig3_methods(s) if fig3 else ()) if m not in methods]
           for s in systems}
    # seed-major order: a grid cut short still holds complete paired sets of methods
    return [Task(s, m, k, variant, quick, root / s / m / f"seed{k}")
            for s in systems for k in seeds for m in per[s]]


#: What the repository keeps of a run: the report regenerates from these alone.
KEPT = ("config.json", "trials.jsonl", "eval.json")


def commit_run(out: Path, log=print) -> None:
    """git-commit the run's KEPT files (only those: other staged work is left alone), so a
    grid's results survive the machine. A run outside a git work tree is left uncommitted."""
    out = Path(out).resolve()
    _git_commit(out, [out / f for f in KEPT if (out / f).exists()], "Reproduction run", log)


def checkpoint_run(out: Path, log=print) -> int:
    """git-commit an unfinished run's config.json, trials.jsonl and the .npz of every trial
    trials.jsonl lists (each .npz is written before its line), so that a clone on another
    machine resumes the run. Returns the number of trials committed."""
    out = Path(out).resolve()
    if not (out / "trials.jsonl").exists():
        return 0
    marks = load_trials(out, arrays=False)
    files = [out / "config.json", out / "trials.jsonl",
             *(out / trial_npz(r.trial) for r in marks)]
    _git_commit(out, [f for f in files if f.exists()],
                f"Reproduction checkpoint, {len(marks)} trials:", log)
    return len(marks)


def _git_commit(out: Path, files: list, message: str, log) -> None:
    """Commit exactly ``files`` (ignored ones too) as "MESSAGE <out relative to the top>"."""
    top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=out, text=True,
                         capture_output=True)
    if top.returncode != 0 or not files:
        log(f"{out}: not in a git work tree, not committed")
        return
    root = Path(top.stdout.strip())
    rel = out.relative_to(root)
    files = [str(f) for f in files]

    def git(*args):
        return subprocess.run(["git", *args], cwd=root, text=True, capture_output=True)

    proc = git("add", "-f", "--", *files)
    if proc.returncode == 0 and git("diff", "--cached", "--quiet", "--", *files).returncode == 0:
        return  # already committed as they are: nothing to do
    if proc.returncode == 0:
        proc = git("commit", "-q", "-m", f"{message} {rel}", "--", *files)
    if proc.returncode != 0:
        log(f"{out}: git failed: {proc.stderr.strip() or proc.stdout.strip()}")


def run_grid(tasks, *, workers: int = 2, client=None, log=print, commit: bool = False,
             checkpoint: bool = False, poll: float = 30.0) -> list[dict]:
    """Run the unfinished tasks; ``client`` (a dask.distributed Client) sends them to a
    cluster, else a local process pool with ``workers`` processes. ``commit``: git-commit
    each run's KEPT files as it finishes. ``checkpoint`` (local pool only): also commit each
    running run's finished trials with their .npz (checkpoint_run), looking every ``poll``
    seconds, for runs longer than a machine is kept. Returns task summaries."""
    todo = [t for t in tasks if not t.done()]
    log(f"{len(tasks)} runs, {len(tasks) - len(todo)} already finished, {len(todo)} to run")
    if not todo:
        return []
    results, t0 = [], time.perf_counter()

    def report(i, res):
        el = time.perf_counter() - t0
        eta = el / i * (len(todo) - i)
        what = ("skipped: another runner has it" if res.get("busy")
                else f"not run: {res['error']}" if res.get("error")
                else f"trials to success {res['trials_to_success']}")
        log(f"[{i}/{len(todo)}] {res['out']}: {what} "
            f"| elapsed {el / 60:.1f} min, remaining about {eta / 60:.1f} min")
        if commit and not res.get("busy") and not res.get("error"):
            if checkpoint:  # its last trials may have finished since the last look
                checkpoint_run(Path(res["out"]), log)
            commit_run(Path(res["out"]), log)

    # the final policy of each run is evaluated from 100 start states (10 in --quick); a local
    # pool shares the CPUs among its workers' GP blocks (a cluster's worker: one thread)
    threads = 1 if client is not None else max(1, block_threads() // workers)
    args = [(t.system, t.config().to_dict(), str(t.out), False, 10 if t.quick else 100,
             threads) for t in todo]
    if client is not None:
        from distributed import as_completed as dask_completed

        futures = [client.submit(run_task, *a, pure=False) for a in args]
        for i, fut in enumerate(dask_completed(futures), 1):
            results.append(fut.result())
            report(i, results[-1])
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            pending = {pool.submit(run_task, *a): t for a, t in zip(args, todo, strict=True)}
            saved = {t.out: len(t.trial_marks()) for t in todo}
            while pending:
                done, _ = wait(pending, timeout=poll if checkpoint else None,
                               return_when=FIRST_COMPLETED)
                for fut in done:
                    pending.pop(fut)
                    results.append(fut.result())
                    report(len(results), results[-1])
                for t in pending.values() if checkpoint else ():
                    if len(t.trial_marks()) > saved[t.out]:
                        saved[t.out] = checkpoint_run(t.out, log)
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m paper_repro.run", description=__doc__)
    ap.add_argument("--systems", nargs="+", default=list(SYSTEMS), choices=list(SYSTEMS))
    ap.add_argument("--methods", nargs="+", default=list(METHODS), metavar="M",
                    help=f"of {', '.join(METHODS)}; fixed-alpha ones may take @alpha "
                    "(aepilco-fixed@0.1)")
    ap.add_argument("--fig3", action="store_true",
                    help="also run the paper's Figure 3 alphas (aepilco-fixed@alpha)")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    ap.add_argument("--seed-list", type=int, nargs="+", default=None, metavar="K",
                    help="exactly these seeds instead of 0..N-1 (e.g. a grid's failures)")
    ap.add_argument("--variant", choices=VARIANTS, default="paper")
    ap.add_argument("--quick", action="store_true", help="2 seeds, 2 trials, tiny budgets")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://...")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--no-commit", action="store_true",
                    help="do not git-commit each finished run's config.json/trials.jsonl")
    ap.add_argument("--checkpoint", action="store_true",
                    help="also git-commit each trial of a running run with its .npz, so a "
                    "clone on another machine resumes it (local workers only)")
    a = ap.parse_args(argv)
    if a.seeds < 1 or a.workers < 1:
        ap.error("--seeds and --workers must be >= 1")
    if a.seed_list is not None and min(a.seed_list) < 0:
        ap.error(f"--seed-list takes seeds >= 0, got {min(a.seed_list)}")
    for m in a.methods:
        try:
            parse_method(m)
        except ValueError as exc:
            ap.error(str(exc))
    seeds = range(2 if a.quick else a.seeds) if a.seed_list is None else sorted(set(a.seed_list))
    tasks = make_tasks(a.systems, a.methods, seeds, a.variant, a.quick, a.out, a.fig3)
    client = None
    if a.scheduler:
        from distributed import Client

        client = Client(a.scheduler)
    try:
        commit = not a.no_commit and not a.quick
        run_grid(tasks, workers=a.workers, client=client, commit=commit,
                 checkpoint=commit and a.checkpoint)
    except KeyboardInterrupt:
        print("interrupted; finished trials are saved, rerun to continue", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
