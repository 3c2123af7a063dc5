"""Input checks that run before CasADi sees anything: a ValueError naming the bad value."""

from __future__ import annotations

import numpy as np


def as_array(a, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """Finite float array of the given shape (None = any size >= 1 along that axis)."""
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {type(a).__name__}") from exc
    if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape,
                                                                             strict=True)):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if arr.size == 0 or any(n == 0 for n in arr.shape):
        raise ValueError(f"{name} is empty (shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name} contains a non-finite value at index {tuple(bad)}: "
                         f"{arr[tuple(bad)]}")
    return arr


def as_covariance(S, name: str, n: int, tol: float = 1e-10) -> np.ndarray:
    """Symmetric positive semi-definite (n, n) matrix; returns its symmetrised copy."""
    S = as_array(S, name, (n, n))
    scale = max(1.0, float(np.abs(S).max()))
    asym = float(np.abs(S - S.T).max())
    if asym > tol * scale:
        raise ValueError(f"{name} is not symmetric (max |S - S^T| = {asym:.3g})")
    S = (S + S.T) / 2
    lam = float(np.linalg.eigvalsh(S).min())
    if lam < -tol * scale:
        raise ValueError(f"{name} is not positive semi-definite (smallest eigenvalue {lam:.3g})")
    return S


def as_finite_scalar(x, name: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {x!r}") from exc
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v
