"""Exact moments of the action squashing u = u_max (9 sin v + sin 3v) / 8 (PILCO's gSat).

u = A sin(w) with w = [v; 3v] jointly Gaussian, so only the moments of sin of a Gaussian are
needed: E[sin w] = exp(-var/2) sin(mean), E[sin w_k sin w_l] = (E cos(w_k - w_l) -
E cos(w_k + w_l)) / 2, and Cov[v, sin w_k] = Cov[v, w_k] E[cos w_k] (Stein's lemma).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import casadi as ca


def squash_moments(m, S, u_max: Sequence[float]):
    """Symbolic moments of u (U,) for v ~ N(m (U,), S (U,U)).

    Returns M (U,), S_y (U,U), C (U,U) with C = S^-1 Cov[v, u].
    """
    U = m.shape[0]
    T = ca.horzcat(ca.DM.eye(U), 3 * ca.DM.eye(U))  # w = T^T v
    mw = T.T @ m
    Sw = T.T @ S @ T
    n = 2 * U
    dw = ca.diag(Sw)
    es = ca.exp(-dw / 2) * ca.sin(mw)
    ec = ca.exp(-dw / 2) * ca.cos(mw)
    Cov = type(m).zeros(n, n)
    for k in range(n):
        for l in range(k, n):
            vm = Sw[k, k] + Sw[l, l] - 2 * Sw[k, l]
            vp = Sw[k, k] + Sw[l, l] + 2 * Sw[k, l]
            val = (ca.exp(-vm / 2) * ca.cos(mw[k] - mw[l])
                   - ca.exp(-vp / 2) * ca.cos(mw[k] + mw[l])) / 2 - es[k] * es[l]
            Cov[k, l] = val
            Cov[l, k] = val
    A = ca.horzcat(ca.diag(ca.DM(u_max) * 9 / 8), ca.diag(ca.DM(u_max) / 8))
    M = A @ es
    Sy = A @ Cov @ A.T
    C = T @ ca.diag(ec) @ A.T
    return M, (Sy + Sy.T) / 2, C


@cache
def squash_function(u_max: tuple[float, ...]):
    """Function ``squash(m (U,), S (U,U)) -> (M (U,), S_y (U,U), C (U,U))``, SX."""
    U = len(u_max)
    m, S = ca.SX.sym("m", U), ca.SX.sym("S", U, U)
    M, Sy, C = squash_moments(m, S, u_max)
    return ca.Function("squash", [m, S], [M, Sy, C], ["m", "S"], ["M", "S_y", "C"])


def squashed(Mv, Sv, Cv, u_max: Sequence[float]):
    """Chain the squashing onto a policy's unsquashed output v ~ (Mv (U,), Sv (U,U)) with
    input-output factor Cv (P,U): returns the moments of u and C (P,U) = S^-1 Cov[x, u]."""
    Mu, Su, Cu = squash_function(tuple(u_max))(Mv, Sv)
    return Mu, Su, Cv @ Cu
