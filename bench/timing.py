"""Timing helper shared by the benchmark scripts and the code-generation notebook."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_time(f: Callable[[], object], repeat: int = 3) -> float:
    """Best of ``repeat`` wall-clock timings of f() in seconds, after one warm-up call
    (kernel compilation, first-call allocations)."""
    f()
    best = float("inf")
    for _ in range(max(1, repeat)):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best
