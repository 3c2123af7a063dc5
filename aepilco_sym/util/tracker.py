"""The best point an optimiser has evaluated, and what it is told where a probe fails.

Used by policy search (learning/optimizer.py) and GP training (gp/): both hand scipy's
L-BFGS-B a ``BestTracker`` in place of the objective, so the best parameters are copied at
evaluation time (later iterates cannot overwrite them) and a probe where the objective or its
gradient is not finite makes the line search back off instead of ending the search.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import numpy as np

log = logging.getLogger(__name__)


def failed_probe(best: float, x: np.ndarray) -> tuple[float, np.ndarray]:
    """What L-BFGS-B is told at a probe where the objective or its gradient is not finite
    (e.g. a far line-search step to log length-scales of -2000, where exp() overflows):
    1e10 + 1e4 |best| (0 before any finite value) with a zero gradient. L-BFGS-B backtracks
    from a large finite value; at +inf it ends the whole search."""
    ref = abs(best) if np.isfinite(best) else 0.0
    return 1e10 + 1e4 * ref, np.zeros_like(x, dtype=float)


class BestTracker:
    """Wraps ``fg(x) -> (value, gradient)`` for a minimiser.

    Records every value in ``history`` (inf where the probe failed), keeps a copy of the best
    finite point (``best_x``, ``best_value``), counts failed probes (``n_failed``) and calls
    ``callback(n_eval, value, best_value)`` after each evaluation. Exceptions listed in
    ``failures`` (e.g. a failed Cholesky) count as failed probes; ``warn`` logs each one.
    """

    def __init__(self, fg: Callable, callback: Callable | None = None, *,
                 failures: tuple[type[BaseException], ...] = (), warn: bool = False):
        self.fg, self.callback = fg, callback
        self.failures, self.warn = failures, warn
        self.history: list[float] = []
        self.best_value, self.best_x = math.inf, None
        self.n_failed = 0

    def record(self, x: np.ndarray, value: float) -> None:
        """Count an evaluation made elsewhere (e.g. an IPOPT iterate) as if made here."""
        self.history.append(value)
        if value < self.best_value:
            self.best_value, self.best_x = value, np.array(x, dtype=float, copy=True)

    def __call__(self, x):
        try:
            value, g = self.fg(x)
            value = float(value)
            failed = not math.isfinite(value) or not np.all(np.isfinite(g))
        except self.failures:
            failed = True
        if failed:
            self.history.append(math.inf)
            self.n_failed += 1
            if self.warn:
                log.warning("non-finite objective or gradient at evaluation %d (max |x| %.3g);"
                            " reported as a large value so that the line search backs off",
                            len(self.history), float(np.max(np.abs(x))))
            value, g = failed_probe(self.best_value, x)
        else:
            self.record(x, value)
        if self.callback is not None:
            self.callback(len(self.history), value, self.best_value)
        return value, g
