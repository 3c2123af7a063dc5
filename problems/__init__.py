"""The four benchmark systems of ../shared/spec/scenarios.md (importable as aepilco_sym.problems)."""

from __future__ import annotations

from .base import Problem
from .cartpole import CARTPOLE

PROBLEMS: dict[str, Problem] = {p.name: p for p in (CARTPOLE,)}


def get_problem(name: str) -> Problem:
    """Return the problem called ``name``; ValueError naming the known ones otherwise."""
    if not isinstance(name, str) or name not in PROBLEMS:
        raise ValueError(f"unknown problem {name!r}; known problems: {', '.join(sorted(PROBLEMS))}")
    return PROBLEMS[name]


__all__ = ["Problem", "PROBLEMS", "get_problem"]
