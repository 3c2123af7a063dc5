"""Small SX Functions as compiled C, for the hot path: CasADi's own code generation of a
Function and of its reverse mode (``adj1_NAME``, which ``casadi.external`` finds), built once
per source into the cache (build.py) and loaded.

Why: the compiled GP block's D x D factorisations (blocks/gp_moments.py, ``block_prep``) are
8 k (forward) and 26 k (reverse) SX instructions per step at D = 6, E = 4, which CasADi's
virtual machine runs in about 0.35 ms per step, 14 ms per J + gradient of the cart pole,
outside the block's threads; as C they take 0.04 ms per step.

The C is compiled without -ffast-math and without contracting products and sums into fused
multiply-adds, so every operation rounds as in the virtual machine: the results are the SX
Function's bit for bit (tests/native/test_sx_c.py).
"""

from __future__ import annotations

import casadi as ca

from .build import CSource, cached_library

#: IEEE arithmetic in the virtual machine's order (no reassociation, no FMA contraction).
#: -O1: the generated functions are long straight-line code; -O2 compiles 2-2.5x longer for
#: about 20% less time.
SX_FLAGS = ("-O1", "-ffp-contract=off")


def sx_source(f: ca.Function) -> str:
    """C of ``f`` and of its first reverse mode ``adj1_<name>`` (CasADi's code generation)."""
    cg = ca.CodeGenerator(f"{f.name()}.c", {"with_header": False})
    cg.add(f)
    cg.add(f.reverse(1))
    return cg.dump()


def compiled_sx(f: ca.Function) -> ca.Function:
    """``f`` (an SX Function) as a loaded C library with the same name, inputs and outputs; its
    reverse mode is the compiled ``adj1_<name>``. Compiled on first use (RuntimeError with the
    compiler's message if that fails)."""
    so = cached_library(f.name(), [CSource(f"{f.name()}.c", sx_source(f), SX_FLAGS)])
    return ca.external(f.name(), str(so))
