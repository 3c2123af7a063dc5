"""Compiled SX Functions (native/sx_c.py) give the SX virtual machine's numbers bit for bit,
forward and reverse: the GP block's D x D factorisations at the sizes of two systems."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from aepilco_sym.blocks.gp_moments import block_prep, block_prep_compiled, prep_name
from aepilco_sym.native.build import compiler
from aepilco_sym.native.sx_c import compiled_sx

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")


def _spd(rng, D):
    A = rng.standard_normal((D, D))
    return 0.3 * A @ A.T / D + 0.01 * np.eye(D)


@pytest.mark.parametrize("D, E", [(6, 4), (5, 1)])  # the cart pole's GP and its policy's
def test_the_compiled_factorisations_equal_the_sx_function_bit_for_bit(D, E):
    rng = np.random.default_rng(D)
    sx, c = block_prep(D, E), block_prep_compiled(D, E)
    assert c.name() == sx.name() == prep_name(D, E) and c.class_name() == "External"
    assert [c.name_in(i) for i in range(c.n_in())] == ["S", "hyp"]
    for _ in range(3):
        S, hyp = _spd(rng, D), 0.5 * rng.standard_normal((D + 2, E))
        out_sx, out_c = sx(S, hyp), c(S, hyp)
        for a, b in zip(out_sx, out_c, strict=True):
            assert np.array_equal(np.array(a), np.array(b))
        seeds = [rng.standard_normal(o.shape) for o in out_sx]
        adj_sx = sx.reverse(1)(S, hyp, *out_sx, *seeds)
        adj_c = c.reverse(1)(S, hyp, *out_c, *seeds)
        assert c.reverse(1).name() == f"adj1_{prep_name(D, E)}"
        for a, b in zip(adj_sx, adj_c, strict=True):
            assert np.array_equal(np.array(a), np.array(b))
            assert np.all(np.isfinite(np.array(a)))


def test_a_compiled_function_inside_a_graph_has_the_same_gradient():
    """Differentiating an MX graph that calls the compiled Function uses its adj1_ code."""
    x = ca.SX.sym("x", 3)
    f = ca.Function("sxc_probe", [x], [ca.vertcat(ca.exp(x[0]) * x[1], ca.log(1 + x[2] ** 2))],
                    ["x"], ["y"])
    c = compiled_sx(f)
    z = ca.MX.sym("z", 3)
    gs = [ca.Function("g", [z], [ca.gradient(ca.sumsqr(h(z)), z)]) for h in (f, c)]
    v = np.array([0.3, -1.2, 2.0])
    assert np.array_equal(np.array(gs[0](v)), np.array(gs[1](v)))
