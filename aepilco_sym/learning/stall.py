"""The progress rule that ends a search early, shared by the BFGS searches (per line search)
and IPOPT on the constrained NLP (per iterate, on its feasible J only)."""

from __future__ import annotations

from ..util.validate import integer


class Stall:
    """Stop once the best J of the last ``window`` steps is less than ``rel_tol`` (relative)
    below the best J before them. An infinite J (a step that does not count) never lowers the
    best, and while the best before the window is infinite the rule never fires."""

    def __init__(self, window: int, rel_tol: float):
        self.window, self.rel_tol = integer(window, "stall window"), float(rel_tol)
        self.best: list[float] = []  # best J after each step

    def __call__(self, it: int, f: float) -> bool:
        self.best.append(min(f, self.best[-1]) if self.best else f)
        if len(self.best) <= self.window:
            return False
        before, now = self.best[-self.window - 1], self.best[-1]
        return before - now < self.rel_tol * abs(before)
