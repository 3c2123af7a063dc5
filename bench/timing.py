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


def best_times(fs: dict[str, Callable[[], object]], repeat: int = 3) -> dict[str, float]:
    """Best of ``repeat`` timings in seconds of each f in ``fs``, the functions taking turns
    (one call each per round, after one warm-up call each).

    On a shared 2-core machine the speed drifts by up to 2x within a minute; timing one
    function's calls after another's puts them in different spells and skews their ratio
    (J + gradient against the exp floor). Taking turns lets every spell reach all of them."""
    for f in fs.values():
        f()
    best = dict.fromkeys(fs, float("inf"))
    for _ in range(max(1, repeat)):
        for name, f in fs.items():
            t = time.perf_counter()
            f()
            best[name] = min(best[name], time.perf_counter() - t)
    return best
