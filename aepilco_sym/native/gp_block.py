"""The compiled GP-moments block (c/gp_block.c) for given sizes, loaded as a CasADi Function.

The C file documents the block: every N-sized part of blocks/gp_moments.py in one call, with a
hand-written exact reverse mode that CasADi's ``external`` finds as ``adj1_<name>`` (and as
``adj2_``, ``adj4_``, ``adj8_`` for reverses of many directions, such as a constraint
Jacobian). Here the sizes are prepended as #defines, the library is built once per sizes,
flags and CPU into the cache (build.py), and loaded. The tests compare it with the pure graph
at round-off.

In-process blocks are built threaded (with c/gp_pool.c, -pthread): the block's output pairs
run on ``block_threads()`` threads (the environment variable AEPILCO_THREADS, else every CPU
this process may use; ``set_block_threads`` changes it for every loaded block): the caller
and a pool of workers that a forked child rebuilds (fork-safe, unlike an OpenMP pool). The
numbers do not depend on the thread count. If the threaded build fails the block is serial.
"""

from __future__ import annotations

import ctypes
import os
import warnings
from functools import cache

import casadi as ca

from .build import CSource, cached_library, package_source

#: Compiler flags. -ffast-math lets gcc vectorise exp through glibc's libmvec (see bench/);
#: -funroll-loops is worth ~6% on the block's reverse pass (256-bit vectors: 25% slower).
#: Generated C (codegen/) uses these as they are: serial, libc and libm only.
BLOCK_FLAGS = ("-O3", "-ffast-math", "-march=native", "-mprefer-vector-width=512",
               "-funroll-loops")

_loaded: dict[str, ctypes.CDLL] = {}  # block name -> its library, for set_block_threads
_threads: int | None = None  # set_block_threads' value; None: from the environment


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def block_threads() -> int:
    """Threads of the compiled blocks: set_block_threads' value, else $AEPILCO_THREADS, else
    the number of CPUs this process may run on."""
    if _threads is not None:
        return _threads
    text = os.environ.get("AEPILCO_THREADS", "").strip()
    if not text:
        return _cpus()
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"AEPILCO_THREADS must be a positive integer, got {text!r}")
    return n


def set_block_threads(n: int | None) -> None:
    """Use ``n`` threads in every compiled block, loaded or later (None: back to
    $AEPILCO_THREADS or the CPU count)."""
    global _threads
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise ValueError(f"threads must be a positive integer or None, got {n!r}")
    _threads = n
    for name, lib in _loaded.items():
        getattr(lib, f"{name}_set_threads")(block_threads())


def block_name(N: int, D: int, E: int, latent: bool) -> str:
    """Exported symbol of the block for these sizes, e.g. gpblock_N200_D6_E4_L1."""
    return f"gpblock_N{N}_D{D}_E{E}_L{int(latent)}"


def block_source(N: int, D: int, E: int, latent: bool, name: str,
                 threaded: bool = False) -> str:
    """C source of the block and its adjoint for fixed sizes, exporting ``name``; with
    ``threaded`` the thread pool (c/gp_pool.c) too, which needs -pthread."""
    head = (f"#define N_ {N}\n#define D_ {D}\n#define E_ {E}\n#define LAT_ {int(latent)}\n"
            f"#define NAME {name}\n")
    if not threaded:
        return head + package_source("gp_block.c")
    return ("#define GP_BLOCK_THREADS\n" + head + package_source("gp_block.c")
            + package_source("gp_pool.c"))


def _build(base: str, N: int, D: int, E: int, latent: bool):
    try:
        text = block_source(N, D, E, latent, base, threaded=True)
        return cached_library(base, [CSource(f"{base}.c", text, (*BLOCK_FLAGS, "-pthread"))],
                              link=("-pthread",))
    except RuntimeError as err:
        warnings.warn(f"building the threaded GP block failed; it runs on one thread "
                      f"({str(err).splitlines()[0]})", RuntimeWarning, stacklevel=3)
        text = block_source(N, D, E, latent, base)
        return cached_library(base, [CSource(f"{base}.c", text, BLOCK_FLAGS)])


@cache
def gp_block_compiled(N: int, D: int, E: int, latent: bool) -> ca.Function:
    """The block (inputs X, m, beta, hyp, iB, ldGa, T, ldG[, iK]; outputs M, C, s[, t]) with
    its exact adjoint, compiled with BLOCK_FLAGS, threaded."""
    base = block_name(N, D, E, latent)
    so = _build(base, N, D, E, latent)
    lib = ctypes.CDLL(str(so))  # the same loaded library as CasADi's: one thread setting
    getattr(lib, f"{base}_set_threads").argtypes = [ctypes.c_int]
    _loaded[base] = lib
    getattr(lib, f"{base}_set_threads")(block_threads())
    return ca.external(base, str(so))
