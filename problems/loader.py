"""Find a Problem by what a user types: a built-in name, FILE.py:NAME, or module:ATTR.

The command line calls this once; everything below it receives the Problem object. The
record comes back with ``source`` set to a spec that finds it again (a file path made
absolute), which a run folder stores so that ``--resume``, replay and export can reload it.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import sys
from pathlib import Path

from .base import Problem


def load_problem(spec: str, builtins: dict[str, Problem]) -> Problem:
    """The Problem that ``spec`` names: a key of ``builtins``, ``path/to/file.py:NAME`` (a
    variable in that file) or ``package.module:NAME`` (an importable module). ValueError
    with the reason otherwise."""
    if not isinstance(spec, str) or not spec:
        raise ValueError(f"a system must be a name, FILE.py:NAME or module:NAME, got {spec!r}")
    if spec in builtins:
        return dataclasses.replace(builtins[spec], source=spec)
    where, colon, attr = spec.rpartition(":")
    if not colon or not where or not attr:
        raise ValueError(f"unknown system {spec!r}; built-in systems: {', '.join(builtins)}; "
                         "or give your own as FILE.py:NAME or module:NAME")
    if where.endswith(".py"):
        path = Path(where).expanduser().resolve()
        if not path.is_file():
            raise ValueError(f"system {spec!r}: no file {path}")
        module = _import_file(path, spec)
        source = f"{path}:{attr}"
    else:
        try:
            module = importlib.import_module(where)
        except ImportError as exc:
            raise ValueError(f"system {spec!r}: cannot import module {where!r} ({exc})") from None
        source = spec
    try:
        obj = getattr(module, attr)
    except AttributeError:
        raise ValueError(f"system {spec!r}: {where} defines no {attr!r}") from None
    if not isinstance(obj, Problem):
        raise ValueError(f"system {spec!r}: {attr} is not an aepilco_sym Problem (its type "
                         f"is {type(obj).__name__})")
    return dataclasses.replace(obj, source=source)


def _import_file(path: Path, spec: str):
    """Import a user's file as a module (its own name, so pickling by reference works in
    this process)."""
    name = f"aepilco_user_{path.stem}"
    if name in sys.modules and getattr(sys.modules[name], "__file__", None) == str(path):
        return sys.modules[name]
    mspec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(mspec)
    sys.modules[name] = module
    try:
        mspec.loader.exec_module(module)
    except Exception as exc:  # the user's file: report any failure with its own message
        del sys.modules[name]
        raise ValueError(f"system {spec!r}: importing {path} failed: "
                         f"{type(exc).__name__}: {exc}") from exc
    return module
