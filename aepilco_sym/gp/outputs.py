"""Per-output work of GP training on several threads.

The E outputs of a dynamics model are independent GPs (full GP: E separate optimisations;
FITC: E terms of one objective), so their work can run side by side; numpy's products and
most of LAPACK release the GIL, so threads suffice. While an ``OutputThreads`` is open, BLAS
runs on one thread and the outputs on $AEPILCO_THREADS threads (the compiled blocks'
setting): the results come back in output order and every sum over outputs is taken in that
order, so the numbers do not depend on the thread count.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack
from typing import TypeVar

from threadpoolctl import threadpool_limits

from ..native import block_threads

T = TypeVar("T")


class OutputThreads:
    """Context for one training run: BLAS on one thread (multi-threaded LAPACK may round
    differently with each thread count, and these threads already use the cores) and one pool
    of min(E, block_threads()) threads, created once and reused by every ``map``."""

    def __init__(self, E: int):
        self.E = E
        self._stack: ExitStack | None = None
        self._pool: ThreadPoolExecutor | None = None

    def __enter__(self) -> OutputThreads:
        self._stack = ExitStack()
        self._stack.enter_context(threadpool_limits(1))
        n = min(self.E, block_threads())
        if n > 1:
            self._pool = self._stack.enter_context(
                ThreadPoolExecutor(n, thread_name_prefix="gp-output"))
        return self

    def __exit__(self, *exc) -> None:
        self._stack.close()
        self._stack = self._pool = None

    def map(self, fn: Callable[[int], T]) -> list[T]:
        """[fn(0), ..., fn(E - 1)], in output order. An exception in any fn(a) is raised
        here (the lowest a's first)."""
        if self._stack is None:
            raise RuntimeError("OutputThreads.map outside its with-block")
        if self._pool is None:
            return [fn(a) for a in range(self.E)]
        return list(self._pool.map(fn, range(self.E)))
