"""Per-output work of GP training on several threads.

The E outputs of a dynamics model are independent GPs (full GP: E separate optimisations;
FITC: E terms of one objective), so their work can run side by side; numpy and LAPACK release
the GIL, so threads suffice. Training runs with BLAS on one thread (``one_blas_thread``) and
the outputs on $AEPILCO_THREADS threads (the compiled blocks' setting): the results come back
in output order and every sum over outputs is taken in that order, so the numbers do not
depend on the thread count.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from threadpoolctl import threadpool_limits

from ..native import block_threads

T = TypeVar("T")


def one_blas_thread():
    """Context: BLAS/LAPACK on one thread (multi-threaded LAPACK may round differently with
    each thread count, and the threads here already use the cores)."""
    return threadpool_limits(1)


def map_outputs(fn: Callable[[int], T], E: int) -> list[T]:
    """[fn(0), ..., fn(E - 1)] on min(E, block_threads()) threads, in output order. An
    exception in any fn(a) is raised here (the lowest a's first)."""
    n = min(E, block_threads())
    if n <= 1:
        return [fn(a) for a in range(E)]
    with ThreadPoolExecutor(n, thread_name_prefix="gp-output") as ex:
        return list(ex.map(fn, range(E)))
