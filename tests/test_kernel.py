"""The compiled Q kernel against the pure-graph reference: values and every adjoint."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import rel_err

from aepilco_sym.ckernel import compiler, qkernel_compiled
from aepilco_sym.qkernel import qkernel_graph

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")


@pytest.mark.parametrize("with_trace", [False, True])
@pytest.mark.parametrize("wrt_all", [False, True])
def test_compiled_kernel_matches_graph(with_trace, wrt_all):
    N, D = 37, 4
    rng = np.random.default_rng(5)
    args = [0.3 * rng.standard_normal((N, D)), 0.3 * rng.standard_normal((N, D)),
            0.2 * rng.standard_normal(N), 0.2 * rng.standard_normal(N),
            rng.standard_normal(N), rng.standard_normal(N)]
    if with_trace:
        W = rng.standard_normal((N, N))
        args.append(W + W.T)
    res = []
    for f in (qkernel_graph(N, D, with_trace), qkernel_compiled(N, D, with_trace)):
        syms = [ca.MX.sym(f.name_in(i), *f.size_in(i)) for i in range(f.n_in())]
        out = f(*syms)
        out = out if with_trace else [out]
        J = 1.3 * out[0] + (0.7 * out[1] if with_trace else 0)
        wrt = syms if wrt_all else syms[:6]  # W_bar skipped when not asked for
        g = ca.Function("g", syms, [J, ca.gradient(J, ca.vertcat(*[ca.vec(s) for s in wrt]))])
        J_val, g_val = g(*args)
        res.append((float(J_val), np.array(g_val).ravel()))
    (J0, g0), (J1, g1) = res
    assert abs(J1 - J0) <= 1e-12 * abs(J0)
    assert rel_err(g1, g0) < 1e-12


def test_loading_compiled_kernels_keeps_denormals():
    """Loading a kernel must not switch the process to flush-to-zero (crtfastmath.o)."""
    from aepilco_sym.ckernel import gp_block_compiled

    gp_block_compiled(7, 2, 2, True)
    qkernel_compiled(7, 2, True)
    tiny = np.array([1e-310])
    assert (tiny * 1.0)[0] == 1e-310 and (tiny / 3)[0] > 0
