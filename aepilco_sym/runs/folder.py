"""A run folder on disk: config.json, trials.jsonl (one line per finished trial) and one
trial_NNN.npz per trial with its data and policy. Every write goes to a temporary file first
and is moved into place with os.replace, so a crash or Ctrl-C never leaves a half-written file;
a trial counts as finished once its line is in trials.jsonl (written after its .npz).

config.json holds the system (its name, and the spec that loads it again: a built-in name,
FILE.py:NAME or module:NAME), the Gymnasium environment id the run learns through (null: the
built-in plant), the LearnerConfig, package versions, the machine (processor and BLAS
kernels: round-off differs between them) and the git commit.
``read_run`` is the one reader of it.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import casadi
import numpy as np
import scipy
import scipy.linalg  # noqa: F401  loads scipy's BLAS, so machine() always lists it
from threadpoolctl import threadpool_info

try:
    import fcntl
except ImportError:  # not POSIX: runs are not locked against each other
    fcntl = None

from .._version import __version__
from ..learning.config import LearnerConfig
from ..learning.records import TrialRecord
from ..plant import Rollout
from ..problems import PROBLEMS, load_problem
from ..problems.base import Problem
from ..util.cpu import cpu_fields

CONFIG = "config.json"
TRIALS = "trials.jsonl"


def trial_npz(k: int) -> str:
    """File name of trial k's arrays: trial_007.npz."""
    return f"trial_{k:03d}.npz"
LOCK = ".lock"


class RunFolderError(ValueError):
    """The folder holds something this run must not overwrite or cannot continue."""


class RunBusyError(RunFolderError):
    """Another process is running this run folder."""


def atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


@contextmanager
def run_lock(out: Path):
    """Hold the run folder ``out`` exclusively while its run continues, so two processes
    (two terminals, two grid runners) never write the same run. Raises RunBusyError at once
    if another process holds it. The lock is the OS's (flock): it ends with the process, so
    a crash leaves nothing stale."""
    if fcntl is None:
        yield
        return
    fd = os.open(Path(out) / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise RunBusyError(f"{out} is being run by another process; wait for it or "
                             "stop it first") from None
    try:
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def versions() -> dict:
    return {"aepilco_sym": __version__, "casadi": casadi.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__, "python": platform.python_version()}


def machine() -> dict:
    """The processor and BLAS kernels a run computes on: runs of one seed agree to the bit
    only where these (and versions()) agree, since BLAS kernels differ in round-off."""
    fields = cpu_fields()  # the family/model numbers tell generations apart
    cpu = ({k: fields[k] for k in ("model name", "cpu family", "model") if k in fields}
           or {"processor": platform.processor() or platform.machine()})
    blas = sorted({f"{d.get('internal_api')} {d.get('version')} {d.get('architecture')}"
                   for d in threadpool_info() if d.get("user_api") == "blas"})
    return {"cpu": cpu, "blas": blas}


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).parent, timeout=5)
        return out.stdout.strip() or None if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


_ENDING = ("trials", "stop_after_success")  # settings that only say when a run ends


@dataclass(frozen=True)
class SavedRun:
    """What config.json of a run folder says."""

    problem: str  # the system's name
    problem_source: str | None  # spec that loads it (load_problem); None: given as an object
    problem_settings: dict | None  # Problem.settings() when the run started (None: older)
    config: LearnerConfig
    versions: dict
    git_commit: str | None
    env: str | None = None  # the Gymnasium id the run learns through; None: the built-in plant
    machines: tuple[str, ...] = ()  # the processors it ran on (cpu_name), from the start's
    # and each resume's record; () where config.json predates the machine record

    def load_problem(self) -> Problem:
        """The run's system, loaded from ``problem_source`` and checked against the settings
        the run started with."""
        return load_saved_problem(self.problem, self.problem_source, self.problem_settings)


def load_saved_problem(name: str, source: str | None, settings: dict | None) -> Problem:
    """The system a folder names: loaded from ``source`` (load_problem's spec) and checked
    against the ``settings`` (Problem.settings()) it was saved with. RunFolderError if it
    cannot be loaded or has changed."""
    if source is None:
        raise RunFolderError(f"this folder's system {name!r} was passed as a Python object, "
                             "so the folder cannot load it; pass the Problem (or "
                             "FILE.py:NAME) explicitly")
    try:
        p = load_problem(source)
    except ValueError as exc:
        raise RunFolderError(f"cannot load this folder's system: {exc}") from None
    if settings is not None:
        now = json.loads(json.dumps(p.settings()))
        diff = sorted(k for k in set(now) | set(settings) if now.get(k) != settings.get(k))
        if diff:
            raise RunFolderError(f"{source} is not the system this folder was made with "
                                 f"(differs in {', '.join(diff)}); pass that Problem "
                                 "explicitly")
    return p


def problem_source(problem: Problem) -> str | None:
    """The spec that loads ``problem`` again: where it was loaded from, or the name of the
    built-in system it is (same name and ODE function); None otherwise."""
    if problem.source:
        return problem.source
    builtin = PROBLEMS.get(problem.name)
    return problem.name if builtin is not None and builtin.ode is problem.ode else None


def read_run(out: Path) -> SavedRun:
    """config.json of the run folder ``out``; RunFolderError if there is none or it cannot be
    read. Folders written before the system moved out of the config are read too."""
    path = Path(out) / CONFIG
    try:
        payload = json.loads(path.read_text())
        cfg = dict(payload["config"])
        problem = payload.get("problem", cfg.get("problem"))
        source = payload.get("problem_source", problem if "problem" not in payload else None)
        config = LearnerConfig.from_dict(cfg)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RunFolderError(f"{out}: no readable aepilco run there ({path}: {exc})") from None
    if not isinstance(problem, str):
        raise RunFolderError(f"{path} names no system")
    env = payload.get("env")
    if env is not None and not isinstance(env, str):
        raise RunFolderError(f"{path}: env must be a Gymnasium id or null, got {env!r}")
    records = [payload, *payload.get("resumed_with", [])]
    names = [cpu_name(r["machine"]) for r in records if isinstance(r.get("machine"), dict)]
    return SavedRun(problem, source, payload.get("problem_settings"), config,
                    payload.get("versions", {}), payload.get("git_commit"), env,
                    tuple(dict.fromkeys(names)))


def cpu_name(record: dict) -> str:
    """'MODEL NAME FAMILY/MODEL' of a machine() record, e.g. 'AMD EPYC 25/17'."""
    cpu = record.get("cpu", {})
    name = cpu.get("model name") or cpu.get("processor") or "unknown processor"
    return f"{name} {cpu['cpu family']}/{cpu['model']}" if "cpu family" in cpu and \
        "model" in cpu else name


def check_run(out: Path, problem: Problem, config: LearnerConfig,
              env_id: str | None = None) -> None:
    """Raise RunFolderError unless ``out`` is free for this run or holds this run.

    A folder with another system, another environment (``env_id``; None: the built-in plant)
    or another configuration (any setting but the number of trials or ``stop_after_success``
    differs: those only say when the run ends) is refused with the differences named.
    Touches nothing.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"--out {out} exists and is not a folder")
    if (out / CONFIG).exists():
        old = read_run(out)
        if old.problem != problem.name:
            raise RunFolderError(f"{out} holds a run of {old.problem!r}, not "
                                 f"{problem.name!r}; choose another --out")
        if old.env != env_id:
            raise RunFolderError(f"{out} holds a run on {_plant(old.env)}, not on "
                                 f"{_plant(env_id)}; choose another --out")
        a, b = old.config.to_dict(), config.to_dict()
        diff = sorted(k for k in a if k not in _ENDING and a[k] != b[k])
        if diff:
            what = ", ".join(f"{k}: {a[k]!r} there, {b[k]!r} now" for k in diff)
            raise RunFolderError(f"{out} holds a different run ({what}); continue it with its "
                                 f"own settings (aepilco run --resume {out}) or choose "
                                 "another --out")
    elif out.exists() and any(p.name != LOCK for p in out.iterdir()):
        raise RunFolderError(f"--out {out} is not empty and holds no aepilco run")


def _plant(env_id: str | None) -> str:
    return "the built-in plant" if env_id is None else f"the environment {env_id}"


def open_run(out: Path, problem: Problem, config: LearnerConfig,
             env_id: str | None = None) -> list[TrialRecord]:
    """Prepare ``out`` for this run (check_run, then create it and write config.json);
    return the trials already finished there, read before anything is written.
    A process that goes on to run the trials calls this while holding ``run_lock(out)``.

    config.json keeps the versions and commit the run was started with; a resume with other
    ones adds them to ``resumed_with``. A finished run's config.json is left as it is."""
    out = Path(out)
    check_run(out, problem, config, env_id)
    done = load_trials(out) if out.is_dir() else []
    out.mkdir(parents=True, exist_ok=True)
    now = {"versions": versions(), "machine": machine(), "git_commit": git_commit()}
    payload = {"problem": problem.name, "problem_source": problem_source(problem),
               "problem_settings": problem.settings(), "env": env_id,
               "config": config.to_dict(), **now}
    old = json.loads((out / CONFIG).read_text()) if (out / CONFIG).exists() else None
    if old is not None:
        same = old.get("config") == json.loads(json.dumps(payload["config"]))  # as stored
        if done and config.finished(done) and same:
            return done  # nothing left to run: its record stays as written
        later = list(old.get("resumed_with", []))
        if now not in later and now != {k: old.get(k) for k in now}:
            later.append(now)
        payload |= {k: old.get(k) for k in now}  # the start's; None if not recorded then
        if later:
            payload["resumed_with"] = later
    atomic_write(out / CONFIG, json.dumps(payload, indent=2).encode())
    return done


def save_trial(out: Path, rec: TrialRecord) -> None:
    """Write trial_NNN.npz, then add its line to trials.jsonl (both atomically)."""
    out = Path(out)
    arrays = {"pred_cost": rec.pred_cost, "pred_cost_std": rec.pred_cost_std,
              "real_cost": rec.real_cost, "final_state": rec.final_state}
    for name in ("hyp", "Xu", "theta", "pred_logdet", "pred_info", *CONSTRAINT_ARRAYS):
        if getattr(rec, name) is not None:
            arrays[name] = getattr(rec, name)
    for i, r in enumerate(rec.rollouts):
        for f in ("x_true", "x_obs", "u", "cost"):
            arrays[f"rollout{i}_{f}"] = getattr(r, f)
    tmp = out / f"trial_{rec.trial:03d}.tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, out / trial_npz(rec.trial))
    lines = [ln for ln in trial_lines(out) if json.loads(ln)["trial"] < rec.trial]
    lines.append(json.dumps(rec.summary() | {"n_rollouts": len(rec.rollouts)}))
    atomic_write(out / TRIALS, ("\n".join(lines) + "\n").encode())


#: a constrained run's per-trial arrays (learning/records.py), absent in other folders
CONSTRAINT_ARRAYS = ("pred_margin", "pred_con_mean", "pred_con_std", "real_violations",
                     "real_violation_max", "real_band_exits")
#: its scalars, kept in trials.jsonl only
CONSTRAINT_SCALARS = ("penalty", "opt_feasible", "opt_restored", "mc_outside", "mc_risk")


def trial_lines(out: Path) -> list[str]:
    """The lines of trials.jsonl (one JSON record per finished trial), blank ones left out."""
    path = Path(out) / TRIALS
    return [ln for ln in path.read_text().splitlines() if ln.strip()] if path.exists() else []


def load_trials(out: Path, arrays: bool = True) -> list[TrialRecord]:
    """The finished trials of a run folder, in order, as TrialRecords.

    ``arrays=False`` reads trials.jsonl alone (no .npz): the records then have no rollouts,
    GP hyperparameters, inducing inputs or policy, but every figure of the report (costs,
    ln|Sigma_t|, times, search outcomes) is there. A repository keeps only config.json and
    trials.jsonl of a run, and the report works from those.
    """
    recs = []
    for ln in trial_lines(out):
        meta = json.loads(ln)
        k = meta["trial"]
        fields = {f: meta[f] for f in ("trial", "n_train", "alpha", "t_gp", "t_opt",
                                       "t_rollout", "opt_status", "opt_iters", "opt_evals",
                                       "J0", "J", "success")}
        fields["J0"], fields["J"] = (float("nan") if v is None else v
                                     for v in (fields["J0"], fields["J"]))
        for name in ("opt_failed", "gp_evals", "t_cpu", "exploration", "J_cost", "J_explore",
                     "start_mixture", *CONSTRAINT_SCALARS):
            fields[name] = meta.get(name)  # absent in older run folders
        if arrays:
            npz = Path(out) / trial_npz(k)
            if not npz.exists():
                raise RunFolderError(
                    f"{out}: trial {k} is in trials.jsonl but {npz.name} is missing, so the "
                    "run cannot be continued or replayed (a repository keeps only config.json "
                    "and trials.jsonl); move the folder away to run it again")
            with np.load(npz) as z:
                arr = {name: z[name] for name in z.files}
            rolls = [Rollout(*(arr[f"rollout{i}_{f}"] for f in ("x_true", "x_obs", "u",
                                                                  "cost")))
                     for i in range(meta["n_rollouts"])]
        else:
            arr = {name: _json_array(meta.get(name)) for name in
                   ("pred_cost", "pred_cost_std", "real_cost", "final_state", "pred_logdet",
                    "pred_info", *CONSTRAINT_ARRAYS)}
            rolls = []
        for name in ("real_violations", "real_band_exits"):  # counts
            if arr.get(name) is not None:
                arr[name] = arr[name].astype(np.int64)
        recs.append(TrialRecord(**fields, pred_cost=arr["pred_cost"],
                                pred_cost_std=arr["pred_cost_std"], real_cost=arr["real_cost"],
                                final_state=arr["final_state"], rollouts=rolls,
                                hyp=arr.get("hyp"), Xu=arr.get("Xu"), theta=arr.get("theta"),
                                pred_logdet=arr.get("pred_logdet"),
                                pred_info=arr.get("pred_info"),
                                **{name: arr.get(name) for name in CONSTRAINT_ARRAYS}))
    return recs


def _json_array(values) -> np.ndarray | None:
    """A (nested) list from trials.jsonl (None for NaN) as a float array; None stays None."""
    if values is None:
        return None

    def nan(v):
        return [nan(x) for x in v] if isinstance(v, list) else (np.nan if v is None else v)
    return np.array(nan(values), dtype=float)


def remove_if_unused(out: Path) -> None:
    """Remove a folder this process created if no trial finished in it (only config.json
    and the lock are there), so a run that fails at once leaves nothing half-made behind."""
    out = Path(out)
    if not out.is_dir() or (out / TRIALS).exists():
        return
    for name in (CONFIG, LOCK):
        (out / name).unlink(missing_ok=True)
    try:
        out.rmdir()
    except OSError:  # something else is in it: leave it
        pass
