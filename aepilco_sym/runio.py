"""A run folder on disk: config.json, trials.jsonl (one line per finished trial) and one
trial_NNN.npz per trial with its data and policy. Every write goes to a temporary file first
and is moved into place with os.replace, so a crash or Ctrl-C never leaves a half-written file;
a trial counts as finished once its line is in trials.jsonl (written after its .npz).
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import subprocess
from contextlib import contextmanager
from pathlib import Path

import numpy as np

try:
    import fcntl
except ImportError:  # not POSIX: runs are not locked against each other
    fcntl = None

from .learner import LearnerConfig, TrialRecord
from .plant import Rollout

CONFIG = "config.json"
TRIALS = "trials.jsonl"
LOCK = ".lock"


class RunFolderError(ValueError):
    """The folder holds something this run must not overwrite or cannot continue."""


class RunBusyError(RunFolderError):
    """Another process is running this run folder."""


def _atomic_write(path: Path, data: bytes) -> None:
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
    import casadi
    import scipy

    from . import __version__

    return {"aepilco_sym": __version__, "casadi": casadi.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__, "python": platform.python_version()}


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).parent, timeout=5)
        return out.stdout.strip() or None if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


_ENDING = ("trials", "stop_after_success")  # settings that only say when a run ends


def check_run(out: Path, config: LearnerConfig) -> None:
    """Raise RunFolderError unless ``out`` is free for ``config``'s run or holds that run.

    A folder with another configuration (any setting but the number of trials or
    ``stop_after_success`` differs: those only say when the run ends) is refused with the
    differing settings named. Touches nothing.
    """
    out = Path(out)
    cfg_path = out / CONFIG
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"--out {out} exists and is not a folder")
    if cfg_path.exists():
        try:
            old = json.loads(cfg_path.read_text())["config"]
        except (ValueError, KeyError) as exc:
            raise RunFolderError(f"{cfg_path} is not a config written by aepilco") from exc
        new = config.to_dict()
        # settings added after the folder was written take their defaults
        defaults = {f.name: f.default for f in dataclasses.fields(LearnerConfig)}
        old = {k: old.get(k, defaults.get(k)) for k in set(old) | set(new)}
        diff = sorted(k for k in set(old) | set(new)
                      if k not in _ENDING and old.get(k) != new.get(k))
        if diff:
            what = ", ".join(f"{k}: {old.get(k)!r} there, {new.get(k)!r} now" for k in diff)
            raise RunFolderError(f"{out} holds a different run ({what}); choose another --out")
    elif out.exists() and any(p.name != LOCK for p in out.iterdir()):
        raise RunFolderError(f"--out {out} is not empty and holds no aepilco run")


def open_run(out: Path, config: LearnerConfig, *, load: bool = True) -> list[TrialRecord]:
    """Prepare ``out`` for ``config`` (check_run, then create it and write config.json);
    return the trials already finished there (an empty list when ``load`` is False).
    A process that goes on to run the trials calls this while holding ``run_lock(out)``."""
    out = Path(out)
    check_run(out, config)
    out.mkdir(parents=True, exist_ok=True)
    payload = {"config": config.to_dict(), "versions": versions(), "git_commit": git_commit()}
    _atomic_write(out / CONFIG, json.dumps(payload, indent=2).encode())
    return load_trials(out) if load else []


def save_trial(out: Path, rec: TrialRecord) -> None:
    """Write trial_NNN.npz, then add its line to trials.jsonl (both atomically)."""
    out = Path(out)
    arrays = {"pred_cost": rec.pred_cost, "pred_cost_std": rec.pred_cost_std,
              "real_cost": rec.real_cost, "final_state": rec.final_state}
    for name in ("hyp", "Xu", "theta", "pred_logdet"):
        if getattr(rec, name) is not None:
            arrays[name] = getattr(rec, name)
    for i, r in enumerate(rec.rollouts):
        for f in ("x_true", "x_obs", "u", "cost"):
            arrays[f"rollout{i}_{f}"] = getattr(r, f)
    tmp = out / f"trial_{rec.trial:03d}.tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, out / f"trial_{rec.trial:03d}.npz")
    lines = [ln for ln in _read_lines(out) if json.loads(ln)["trial"] < rec.trial]
    lines.append(json.dumps(rec.summary() | {"n_rollouts": len(rec.rollouts)}))
    _atomic_write(out / TRIALS, ("\n".join(lines) + "\n").encode())


def _read_lines(out: Path) -> list[str]:
    path = Path(out) / TRIALS
    return [ln for ln in path.read_text().splitlines() if ln.strip()] if path.exists() else []


def load_trials(out: Path) -> list[TrialRecord]:
    """The finished trials of a run folder, in order, as TrialRecords."""
    recs = []
    for ln in _read_lines(out):
        meta = json.loads(ln)
        k = meta["trial"]
        with np.load(Path(out) / f"trial_{k:03d}.npz") as z:
            arr = {name: z[name] for name in z.files}
        rolls = [Rollout(*(arr[f"rollout{i}_{f}"] for f in ("x_true", "x_obs", "u", "cost")))
                 for i in range(meta["n_rollouts"])]
        fields = {f: meta[f] for f in ("trial", "n_train", "alpha", "t_gp", "t_opt",
                                       "t_rollout", "opt_status", "opt_iters", "opt_evals",
                                       "J0", "J", "success")}
        fields["J0"], fields["J"] = (float("nan") if v is None else v
                                     for v in (fields["J0"], fields["J"]))
        fields["opt_failed"] = meta.get("opt_failed")  # absent in older run folders
        recs.append(TrialRecord(**fields, pred_cost=arr["pred_cost"],
                                pred_cost_std=arr["pred_cost_std"], real_cost=arr["real_cost"],
                                final_state=arr["final_state"], rollouts=rolls,
                                hyp=arr.get("hyp"), Xu=arr.get("Xu"), theta=arr.get("theta"),
                                pred_logdet=arr.get("pred_logdet")))
    return recs
