"""Export a run's learned policy into a folder of its own, to load or compile elsewhere.

``export_policy(run_dir, out_dir)`` writes policy.json and policy.npz (runs/shipped.py reads
them back: ``load_policy``), the policy as libm-only C (policy.c, policy.h: the function
``aepilco_policy``, codegen/policy_c.py), policy_main.c (a program that prints the actions
of the states it reads) and README.txt (how to build and call them). The folder is written
under a temporary name beside it and renamed at the end, so it is either whole or absent.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import uuid
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ..codegen.policy_c import policy_main_source, policy_source
from ..problems.base import Problem
from .folder import read_run
from .policy import load_run_policy
from .shipped import (
    FORMAT_VERSION,
    POLICY_JSON,
    POLICY_NPZ,
    PolicyFileError,
    ShippedPolicy,
    shipped_policy,
)

#: The C function an export defines (policy.h declares it).
C_NAME = "aepilco_policy"


def export_policy(run_dir, out_dir, trial: int | None = None, force: bool = False,
                  problem: Problem | None = None) -> Path:
    """Write the policy ``run_dir`` hands over (load_run_policy; or that of ``trial``)
    into the new folder ``out_dir``; returns it.

    An existing ``out_dir`` must be empty, or with ``force`` an earlier export (it is then
    replaced whole). ValueError (PolicyFileError, RunFolderError) naming the bad value, with
    nothing written, otherwise. ``problem``: the run's system, if the folder cannot load it."""
    run_dir, out = Path(run_dir), Path(out_dir)
    check_target(out, force)
    if not run_dir.is_dir():
        raise PolicyFileError(f"run folder {run_dir} does not exist")
    rp = load_run_policy(run_dir, trial, problem)
    return write_export(out, rp.problem, rp.policy, rp.theta, run_dir, rp.trial,
                        read_run(run_dir).git_commit)


def write_export(out, problem: Problem, policy, theta, source, trial: int | None = None,
                 source_git_commit: str | None = None,
                 extra: dict[str, bytes] | None = None) -> Path:
    """Write the export folder ``out`` of ``policy`` with parameters theta on ``problem``,
    made in the folder ``source`` (a run folder and its ``trial``, or another), with the
    ``extra`` files (name -> content) beside the export's own. The caller has checked
    ``out`` (check_target) before the work that made the policy."""
    out = Path(out)
    created = datetime.now(UTC).isoformat(timespec="seconds")
    sp = shipped_policy(problem, policy, theta, source, trial, source_git_commit, created)
    comment = f"   Exported from {sp.run_dir}{_trial_text(sp)} on {created}."
    src, hdr = policy_source(problem, policy, theta, C_NAME, comment=comment,
                             header="policy.h")
    buf = io.BytesIO()
    np.savez(buf, **sp.table.arrays)
    files = {POLICY_JSON: json_text(sp.to_json()).encode(),
             POLICY_NPZ: buf.getvalue(), "policy.c": src.encode(), "policy.h": hdr.encode(),
             "policy_main.c": policy_main_source(problem, C_NAME, "policy.h").encode(),
             "README.txt": readme_text(sp, problem).encode()} | dict(extra or {})
    write_folder(out, files)
    return out


def _trial_text(sp: ShippedPolicy) -> str:
    return "" if sp.trial is None else f", trial {sp.trial},"


def json_text(payload: dict) -> str:
    """A JSON object with one key per line (lists and objects inside kept on theirs)."""
    lines = [f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in payload.items()]
    return "{\n" + ",\n".join(lines) + "\n}\n"


def check_target(out: Path, force: bool, marker: str = POLICY_JSON,
                 what: str = "policy export") -> None:
    """PolicyFileError unless ``out`` is free for a folder of its kind (``what``, recognised
    by its file ``marker``): absent, empty, or (with ``force``) an earlier one."""
    if out.exists() and not out.is_dir():
        raise PolicyFileError(f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not (out / marker).is_file():
            raise PolicyFileError(f"{out} is not empty and holds no {what} (no {marker}); "
                                  "choose a new folder")
        if not force:
            raise PolicyFileError(f"{out} already holds a {what}; choose a new folder or "
                                  "pass --force (force=True) to replace it")


def write_folder(out: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` (name -> content) into a temporary folder beside ``out``, then put it
    in out's place (replacing what is there whole), so ``out`` is never half written."""
    out = Path(os.path.abspath(out))  # "." has no name to put beside it
    tag = f"{os.getpid()}-{uuid.uuid4().hex[:8]}"
    tmp = out.with_name(f".{out.name}.tmp-{tag}")
    old = out.with_name(f".{out.name}.old-{tag}")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp.mkdir()
    except OSError as exc:
        raise PolicyFileError(f"cannot create the folder {out}: {exc}") from None
    try:
        for name, data in files.items():
            with open(tmp / name, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        if out.exists():  # empty, or an earlier export replaced with force
            os.rename(out, old)
        os.rename(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if old.exists() and not out.exists():
            os.rename(old, out)
        raise
    shutil.rmtree(old, ignore_errors=True)


def readme_text(sp: ShippedPolicy, problem: Problem) -> str:
    """README.txt of an export folder: what the policy is, how to load, build and call it."""
    x0 = [f"{v:g}" for v in problem.mu0]  # the start state, as an example
    umax = ", ".join(f"{v:g}" for v in sp.u_max)
    law = ("v_a = sum_i beta[a, i] exp(-|y / lengthscales[a] - centres_scaled[a, i]|^2 / 2)"
           if sp.kind == "rbf" else "v = W y + b")  # the names of the arrays in policy.npz
    terms = ", ".join(sp.state_names[i] if f == "x" else f"{f}({sp.state_names[i]})"
                      for f, i in sp.table.inputs)
    size = f"{sp.n_centres} centres" if sp.kind == "rbf" else "linear"
    return f"""A learned policy of the system {sp.system} ({sp.kind}, {size}), exported by
aepilco_sym {sp.version} on {sp.created}
from {sp.run_dir}{_trial_text(sp).rstrip(",")}.

u = pi(x): x is the ODE state ({', '.join(sp.state_names)}),
u the action ({', '.join(sp.action_names)}), |u| <= u_max = ({umax}).
The plant holds each action for dt = {sp.dt:g} s.

Python (aepilco-sym installed; the call itself needs only numpy):

    import aepilco_sym
    policy = aepilco_sym.load_policy("path/to/this/folder")
    u = policy([{', '.join(x0)}])   # action (U,); states (k, D0) give (k, U)

C (libm only): build and run the test program,

    cc -O2 -std=c99 policy.c policy_main.c -lm -o policy_main
    ./policy_main {' '.join(x0)}        # one state: prints its action(s) with %.17g
    ./policy_main < states.txt   # {len(x0)} numbers per state: one line of actions each

or, in your own program, #include "policy.h" and compile policy.c with it (-lm):

    void {C_NAME}(const double x[{C_NAME.upper()}_NX], double u[{C_NAME.upper()}_NU]);

What is computed: the policy inputs y = ({terms}),
u = u_max (9 sin v + sin 3v) / 8, with
{law}.

Files: {POLICY_JSON} (what the policy is, format_version {FORMAT_VERSION}), {POLICY_NPZ} (the
tables above, numpy arrays), policy.c and policy.h, policy_main.c, this README.txt.
"""
