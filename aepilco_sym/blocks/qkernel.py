"""The hot block of exact moment matching: reductions of Q = exp(L), L = u 1^T + 1 v^T + A B^T.

For one output pair (a, b) of the GP, Q_ab (N, N) holds E[k_a(x_i, x) k_b(x_j, x)] up to a
scalar (see gp_moments.py). Only two reductions of it are ever needed:

    s = w_a^T Q w_b          (the beta_a^T Q_ab beta_b term of the covariance)
    t = sum(W * Q)            (tr(iK_a Q_aa) for symmetric W = iK_a; diagonal pairs only)

This module holds the pure-graph (MX) reference of that kernel: the "graph" backend of
gp_moments.py. The "compiled" backend does the same reductions inside one fused C block
(native/c/gp_block.c); the tests compare it against this graph.
"""

from __future__ import annotations

from functools import cache

import casadi as ca


@cache
def qkernel_graph(N: int, D: int, with_trace: bool) -> ca.Function:
    """Function ``qkernel(A (N,D), B (N,D), u (N,), v (N,), wa (N,), wb (N,)[, W]) -> s[, t]``.

    MX; ones-vector products broadcast u and v (repmat would make the adjoint a chain of N sums).
    """
    A, B = ca.MX.sym("A", N, D), ca.MX.sym("B", N, D)
    u, v = ca.MX.sym("u", N), ca.MX.sym("v", N)
    wa, wb = ca.MX.sym("wa", N), ca.MX.sym("wb", N)
    ones = ca.DM.ones(N, 1)
    L = u @ ones.T + ones @ v.T + A @ B.T
    Q = ca.exp(L)
    s = wa.T @ (Q @ wb)
    ins, names = [A, B, u, v, wa, wb], ["A", "B", "u", "v", "wa", "wb"]
    outs, onames = [s], ["s"]
    if with_trace:
        W = ca.MX.sym("W", N, N)
        ins.append(W)
        names.append("W")
        outs.append(ca.sum1(ca.sum2(W * Q)))
        onames.append("t")
    tag = "tr" if with_trace else "s"
    return ca.Function(f"qkernel_{tag}_graph", ins, outs, names, onames)
