"""Small dense linear algebra as SX sub-Functions called from the MX graphs.

The matrices here are D x D with D <= 10 (input dimensions, cost geometry, state covariances),
so an unrolled SX Cholesky is exact, differentiable, code-generatable and costs microseconds.
(``ca.chol`` has no MX version, and log(det(.)) underflows; see casadi-notes.md.)
"""

from __future__ import annotations

from functools import cache

import casadi as ca

#: Floor on the Cholesky pivots of a predicted state covariance (variance units). A pivot below
#: it is replaced by it, so ln|Sigma| >= n * ln(1e-20) and no NaN reaches the objective.
PIVOT_FLOOR = 1e-20


def _chol_lower(A: ca.SX, floor: float | None) -> ca.SX:
    """Lower Cholesky factor L (n, n) of the symmetric part of A, unrolled in SX."""
    n = A.shape[0]
    A = (A + A.T) / 2
    L = [[ca.SX(0) for _ in range(n)] for _ in range(n)]
    for j in range(n):
        piv = A[j, j] - sum((L[j][k] * L[j][k] for k in range(j)), ca.SX(0))
        if floor is not None:
            piv = ca.fmax(piv, floor)
        L[j][j] = ca.sqrt(piv)
        for i in range(j + 1, n):
            s = A[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), ca.SX(0))
            L[i][j] = s / L[j][j]
    return ca.vertcat(*[ca.horzcat(*row) for row in L])


def _tril_inverse(L: ca.SX) -> ca.SX:
    """Inverse of a lower-triangular SX matrix by forward substitution."""
    n = L.shape[0]
    Li = [[ca.SX(0) for _ in range(n)] for _ in range(n)]
    for j in range(n):
        Li[j][j] = 1 / L[j, j]
        for i in range(j + 1, n):
            s = -sum((L[i, k] * Li[k][j] for k in range(j, i)), ca.SX(0))
            Li[i][j] = s / L[i, i]
    return ca.vertcat(*[ca.horzcat(*row) for row in Li])


@cache
def spd_inv_logdet(n: int, floor: float | None = None) -> ca.Function:
    """Function ``spd_inv_logdet_n(A) -> (Ainv, logdet)`` for SPD A (n, n).

    With ``floor`` the Cholesky pivots are clipped from below (``PIVOT_FLOOR`` for covariances).
    """
    A = ca.SX.sym("A", n, n)
    L = _chol_lower(A, floor)
    Li = _tril_inverse(L)
    logdet = 2 * ca.sum1(ca.log(ca.diag(L)))
    tag = "" if floor is None else "_floored"
    return ca.Function(
        f"spd_inv_logdet{n}{tag}", [A], [Li.T @ Li, logdet], ["A"], ["Ainv", "logdet"]
    )


@cache
def spd_logdet(n: int, floor: float | None = PIVOT_FLOOR) -> ca.Function:
    """Function ``spd_logdet_n(A) -> logdet``: ln|A| from a Cholesky factor (pivots floored)."""
    A = ca.SX.sym("A", n, n)
    L = _chol_lower(A, floor)
    return ca.Function(f"spd_logdet{n}", [A], [2 * ca.sum1(ca.log(ca.diag(L)))], ["A"], ["logdet"])
