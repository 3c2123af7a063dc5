"""Systems to learn: the ``Problem`` record and the four benchmark systems of scenarios.md
(installed as aepilco_sym.problems). ``load_problem`` finds one by name, FILE.py:NAME or
module:NAME (the command line's single look-up)."""

from __future__ import annotations

from .base import Problem
from .cart_double_pendulum import CART_DOUBLE_PENDULUM
from .cartpole import CARTPOLE
from .double_pendulum import DOUBLE_PENDULUM
from .loader import load_problem as _load
from .pendubot import PENDUBOT

PROBLEMS: dict[str, Problem] = {
    p.name: p for p in (CARTPOLE, PENDUBOT, DOUBLE_PENDULUM, CART_DOUBLE_PENDULUM)
}


def get_problem(name: str) -> Problem:
    """The built-in problem called ``name``; ValueError naming the known ones otherwise."""
    if not isinstance(name, str) or name not in PROBLEMS:
        raise ValueError(f"unknown problem {name!r}; known problems: {', '.join(sorted(PROBLEMS))}")
    return PROBLEMS[name]


def load_problem(spec: str) -> Problem:
    """A built-in name, ``FILE.py:NAME`` or ``module:NAME`` -> the Problem (``source`` set)."""
    return _load(spec, PROBLEMS)


__all__ = ["CARTPOLE", "CART_DOUBLE_PENDULUM", "DOUBLE_PENDULUM", "PENDUBOT", "PROBLEMS",
           "Problem", "get_problem", "load_problem"]
