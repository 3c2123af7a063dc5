"""The squared-exponential (SE-ARD) covariance in numpy, its Cholesky, and the input checks of
GP training and prediction.

k(x, x') = sf^2 exp(-sum_d (x_d - x'_d)^2 / (2 ell_d^2)); hyp (D+2, E): column a =
[log ell_1..ell_D, log sf, log sn] of output a (NOTATION.md).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dpotrf, dtrtri

from ..util.validate import as_array

LOG_2PI = math.log(2.0 * math.pi)


class CholeskyError(Exception):
    """A matrix that should be positive definite is not, numerically."""


def chol(A: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor of A; CholeskyError if A is not numerically positive definite."""
    L, info = dpotrf(A, lower=1, clean=1)
    if info != 0:
        raise CholeskyError(f"Cholesky failed (info={info})")
    return L


def tri_inv(L: np.ndarray) -> np.ndarray:
    """Inverse of a lower-triangular L with a nonzero diagonal (a Cholesky factor)."""
    Li, info = dtrtri(L, lower=1)
    if info != 0:
        raise CholeskyError(f"triangular inverse failed (info={info})")
    return Li


def sqdist(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances between rows (A, B already divided by the length-scales).
    In place after the first two arrays (the same values as the plain expression): at GP
    sizes each fresh array is an mmap whose page faults cost as much as the pass."""
    AB = A @ B.T
    AB *= 2.0
    d2 = (A * A).sum(1)[:, None] + (B * B).sum(1)[None, :]
    d2 -= AB
    return np.maximum(d2, 0.0, out=d2)


def se_kernel(A: np.ndarray, B: np.ndarray, ell: np.ndarray, sf2: float) -> np.ndarray:
    """K (len(A), len(B)) with entries sf2 exp(-|(a - b) / ell|^2 / 2)."""
    K = sqdist(A / ell, B / ell)
    K *= -0.5
    np.exp(K, out=K)
    K *= sf2
    return K


def log_std(X: np.ndarray) -> np.ndarray:
    """Log of the per-dimension std of X (reference of the length-scale curb); a constant
    column (std 0, e.g. N = 1) uses std 1."""
    s = X.std(axis=0)
    s = np.where(s > 0, s, 1.0)
    return np.log(s)


def check_xy(X, Y) -> tuple[np.ndarray, np.ndarray]:
    """Training inputs X (N, D) and targets Y (N, E), finite, with the same number of rows."""
    X = as_array(X, "X", ("N", "D"))
    Y = as_array(Y, "Y", ("N", "E"))
    if Y.shape[0] != X.shape[0]:
        raise ValueError(f"Y has {Y.shape[0]} rows but X has {X.shape[0]} (shapes {Y.shape}, "
                         f"{X.shape})")
    return X, Y


def check_hyp(hyp, D: int, E: int, name: str = "hyp") -> np.ndarray:
    """Hyperparameters (D+2, E), finite."""
    return as_array(hyp, name, (D + 2, E))
