"""The compiled GP-moments block (c/gp_block.c) for given sizes, loaded as a CasADi Function.

The C file documents the block: every N-sized part of blocks/gp_moments.py in one call, with a
hand-written exact reverse mode that CasADi's ``external`` finds as ``adj1_<name>``. Here the
sizes are prepended as #defines, the library is built once per sizes, flags and CPU into the
cache (build.py), and loaded. The tests compare it with the pure graph at round-off.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from .build import CSource, cached_library, package_source

#: Compiler flags. -ffast-math lets gcc vectorise exp through glibc's libmvec (see bench/);
#: -funroll-loops is worth ~6% on the block's reverse pass (256-bit vectors: 25% slower).
BLOCK_FLAGS = ("-O3", "-ffast-math", "-march=native", "-mprefer-vector-width=512",
               "-funroll-loops")


def block_name(N: int, D: int, E: int, latent: bool) -> str:
    """Exported symbol of the block for these sizes, e.g. gpblock_N200_D6_E4_L1."""
    return f"gpblock_N{N}_D{D}_E{E}_L{int(latent)}"


def block_source(N: int, D: int, E: int, latent: bool, name: str) -> str:
    """C source of the block and its adjoint for fixed sizes, exporting ``name``."""
    head = (f"#define N_ {N}\n#define D_ {D}\n#define E_ {E}\n#define LAT_ {int(latent)}\n"
            f"#define NAME {name}\n")
    return head + package_source("gp_block.c")


@cache
def gp_block_compiled(N: int, D: int, E: int, latent: bool) -> ca.Function:
    """The block (inputs X, m, beta, hyp, iB, ldGa, T, ldG[, iK]; outputs M, C, s[, t]) with
    its exact adjoint, compiled with BLOCK_FLAGS."""
    base = block_name(N, D, E, latent)
    so = cached_library(base, [CSource(f"{base}.c", block_source(N, D, E, latent, base),
                                       BLOCK_FLAGS)])
    return ca.external(base, str(so))
