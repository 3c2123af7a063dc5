"""The four benchmark systems of scenarios.md (importable as aepilco_sym.problems)."""

from __future__ import annotations

from .base import Problem
from .cart_double_pendulum import CART_DOUBLE_PENDULUM
from .cartpole import CARTPOLE
from .double_pendulum import DOUBLE_PENDULUM
from .pendubot import PENDUBOT

PROBLEMS: dict[str, Problem] = {
    p.name: p for p in (CARTPOLE, PENDUBOT, DOUBLE_PENDULUM, CART_DOUBLE_PENDULUM)
}


def get_problem(name: str) -> Problem:
    """Return the problem called ``name``; ValueError naming the known ones otherwise."""
    if not isinstance(name, str) or name not in PROBLEMS:
        raise ValueError(f"unknown problem {name!r}; known problems: {', '.join(sorted(PROBLEMS))}")
    return PROBLEMS[name]


__all__ = ["Problem", "PROBLEMS", "get_problem"]
