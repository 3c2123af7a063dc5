"""A learned policy to ship: its tables and what it is, read from an export folder or taken
from a run folder; called, it needs numpy alone.

An export folder (runs/export.py writes one) holds ``policy.json`` and ``policy.npz``:

* policy.json: ``format_version`` (an integer; this module reads up to FORMAT_VERSION), the
  policy ``kind`` ("rbf" or "linear"), the ``system`` name, ``state_names`` (D0),
  ``action_names`` (U), ``u_max`` (U), ``dt`` (s, each action is held that long), the input
  map ``inputs`` (P pairs [fn, state index], fn "x", "sin" or "cos": the policy inputs built
  from the ODE state, in order), ``shapes`` (array name -> shape), ``n_centres`` (null for
  the linear policy), ``run_dir``, ``trial`` and ``run_git_commit`` (where it came from),
  ``aepilco_sym_version`` and ``git_commit`` (of the package that exported it), ``created``.
* policy.npz: the tables of policy/table.py, float arrays only (read with allow_pickle=False).
"""

from __future__ import annotations

import json
import numbers
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._version import __version__
from ..policy.table import PolicyTable
from ..problems.base import Problem
from .folder import CONFIG, git_commit, read_run
from .policy import RunPolicy, load_run_policy

#: The newest policy.json layout this package reads (and the one it writes).
FORMAT_VERSION = 1
POLICY_JSON = "policy.json"
POLICY_NPZ = "policy.npz"


class PolicyFileError(ValueError):
    """An export folder that cannot be read: missing, malformed, or from a newer format."""


@dataclass(frozen=True)
class ShippedPolicy:
    """``u = policy(x)``: action (U,) at ODE state x (D0,), or actions (k, U) at (k, D0)."""

    table: PolicyTable = field(repr=False)
    system: str
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    dt: float
    run_dir: str | None  # the run folder it came from
    trial: int | None  # the trial of that run that ran it
    run_git_commit: str | None = None  # the commit the run was made with
    version: str = __version__  # aepilco_sym that made the tables
    git_commit: str | None = None  # and its commit
    created: str | None = None  # when it was exported (None: taken from a run folder)

    def __repr__(self) -> str:
        size = f", {self.n_centres} centres" if self.kind == "rbf" else ""
        return (f"ShippedPolicy({self.system}, {self.kind}{size}, from {self.run_dir} "
                f"trial {self.trial})")

    def __call__(self, x) -> np.ndarray:
        u = self.table(x)
        return u[0] if np.ndim(x) == 1 else u

    @property
    def kind(self) -> str:
        return self.table.kind

    @property
    def u_max(self) -> tuple[float, ...]:
        return self.table.u_max

    @property
    def n_centres(self) -> int | None:
        return self.table.n_centres

    def to_json(self) -> dict:
        """policy.json's content (format FORMAT_VERSION)."""
        return {"format_version": FORMAT_VERSION, "kind": self.kind, "system": self.system,
                "state_names": list(self.state_names), "action_names": list(self.action_names),
                "u_max": list(self.u_max), "dt": self.dt,
                "inputs": [list(t) for t in self.table.inputs],
                "shapes": {k: list(v.shape) for k, v in self.table.arrays.items()},
                "n_centres": self.n_centres, "run_dir": self.run_dir, "trial": self.trial,
                "run_git_commit": self.run_git_commit, "aepilco_sym_version": self.version,
                "git_commit": self.git_commit, "created": self.created}


def shipped_policy(problem: Problem, policy, theta, source, trial: int | None = None,
                   source_git_commit: str | None = None,
                   created: str | None = None) -> ShippedPolicy:
    """The ShippedPolicy of ``policy`` (RBFPolicy or LinearPolicy) with parameters theta on
    ``problem``, made in the folder ``source`` (a run folder and its ``trial``, or another)."""
    p = problem
    return ShippedPolicy(PolicyTable.from_policy(p, policy, theta), p.name, p.state_names,
                         p.action_names, p.dt, str(Path(source).resolve()), trial,
                         source_git_commit, __version__, git_commit(), created)


def shipped_from_run(rp: RunPolicy, run_dir, run_git_commit: str | None = None,
                     created: str | None = None) -> ShippedPolicy:
    """The ShippedPolicy of a run's policy ``rp`` (load_run_policy)."""
    return shipped_policy(rp.problem, rp.policy, rp.theta, run_dir, rp.trial, run_git_commit,
                          created)


def load_policy(path, trial: int | None = None) -> ShippedPolicy:
    """The policy in ``path``: an export folder (policy.json), or a run folder (config.json),
    whose handed-over policy it takes (load_run_policy; or that of ``trial``).

    PolicyFileError / RunFolderError (both ValueError) naming what is wrong otherwise."""
    path = Path(path)
    if (path / POLICY_JSON).is_file():
        sp = read_export(path)
        if trial is not None and trial != sp.trial:
            raise PolicyFileError(f"{path} is an export of trial {sp.trial}; trial= chooses "
                                  f"among the trials of a run folder, got {trial!r}")
        return sp
    if (path / CONFIG).is_file():
        return shipped_from_run(load_run_policy(path, trial), path, read_run(path).git_commit)
    if not path.exists():
        raise PolicyFileError(f"{path} does not exist")
    raise PolicyFileError(f"{path} is neither a policy export (no {POLICY_JSON}) nor a run "
                          f"folder (no {CONFIG})")


def _field(meta: dict, key: str, ok, what: str, where: Path):
    if key not in meta:
        raise PolicyFileError(f"{where}: {key!r} is missing")
    if not ok(meta[key]):
        raise PolicyFileError(f"{where}: {key} must be {what}, got {meta[key]!r}")
    return meta[key]


def _is_int(v) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def _names(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(s, str) for s in v)


def read_export(folder) -> ShippedPolicy:
    """The ShippedPolicy of the export folder ``folder`` (policy.json and policy.npz)."""
    folder = Path(folder)
    jpath, npath = folder / POLICY_JSON, folder / POLICY_NPZ
    try:
        meta = json.loads(jpath.read_text())
    except (OSError, ValueError) as exc:
        raise PolicyFileError(f"{folder}: no readable policy export ({jpath}: {exc})") from None
    if not isinstance(meta, dict):
        raise PolicyFileError(f"{jpath} holds no JSON object")
    ver = _field(meta, "format_version", _is_int, "an integer", jpath)
    if ver > FORMAT_VERSION:
        raise PolicyFileError(f"{jpath} has format_version {ver}, newer than this aepilco_sym "
                              f"{__version__} reads (up to {FORMAT_VERSION}); install a newer "
                              "aepilco-sym to load it")
    if ver < 1:
        raise PolicyFileError(f"{jpath}: format_version must be >= 1, got {ver}")
    kind = _field(meta, "kind", lambda v: v in ("rbf", "linear"), "'rbf' or 'linear'", jpath)
    states = _field(meta, "state_names", _names, "a list of names", jpath)
    acts = _field(meta, "action_names", _names, "a list of names", jpath)
    shapes = _field(meta, "shapes", lambda v: isinstance(v, dict) and all(
        isinstance(s, list) and all(_is_int(n) for n in s) for s in v.values()),
        "an object of array shapes", jpath)
    inputs = _field(meta, "inputs", lambda v: isinstance(v, list) and all(
        isinstance(t, list) and len(t) == 2 and isinstance(t[0], str) and _is_int(t[1])
        for t in v), "a list of [fn, state index] pairs", jpath)
    u_max = _field(meta, "u_max", lambda v: isinstance(v, list) and len(v) == len(acts) and all(
        isinstance(x, numbers.Real) for x in v), f"a list of {len(acts)} numbers", jpath)
    dt = _field(meta, "dt", lambda v: isinstance(v, numbers.Real) and v > 0,
                "a number > 0", jpath)
    arrays = _read_arrays(npath, shapes)
    try:
        table = PolicyTable(kind, len(states), tuple(map(tuple, inputs)), tuple(u_max), arrays)
    except ValueError as exc:
        raise PolicyFileError(f"{folder}: {exc}") from None
    if meta.get("n_centres") != table.n_centres:
        raise PolicyFileError(f"{jpath}: n_centres is {meta.get('n_centres')!r}, but the "
                              f"tables have {table.n_centres}")
    return ShippedPolicy(table, str(meta.get("system")), tuple(states), tuple(acts), float(dt),
                         meta.get("run_dir"), meta.get("trial"), meta.get("run_git_commit"),
                         str(meta.get("aepilco_sym_version")), meta.get("git_commit"),
                         meta.get("created"))


def _read_arrays(npath: Path, shapes: dict) -> dict[str, np.ndarray]:
    """The arrays of policy.npz, each of the shape policy.json gives it."""
    try:
        with np.load(npath, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise PolicyFileError(f"{npath} cannot be read: {exc}") from None
    if set(arrays) != set(shapes):
        raise PolicyFileError(f"{npath} holds the arrays {sorted(arrays)}, policy.json "
                              f"lists {sorted(shapes)}")
    for k, a in arrays.items():
        if a.dtype.kind != "f" or list(a.shape) != shapes[k]:
            raise PolicyFileError(f"{npath}: array {k} is {a.dtype} {a.shape}, policy.json "
                                  f"says float {tuple(shapes[k])}")
    return arrays
