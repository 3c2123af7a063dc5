"""Input checks that run before CasADi or LAPACK sees anything: a ValueError naming the value.

One style for the whole package: ``as_array`` for arrays of a known shape, ``as_covariance``
for covariance matrices, ``finite_scalar`` and ``integer`` for settings. Messages name the
argument, the shape that was wanted (with letters for free sizes) and what was given.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

Dim = int | str | None  # a fixed size, a named free size ("n", "D"), or any size


def _shape_text(shape: tuple[Dim, ...]) -> str:
    parts = ["n" if s is None else str(s) for s in shape]
    return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"


def as_array(a, name: str, shape: tuple[Dim, ...]) -> np.ndarray:
    """Finite float array of ``shape``: an int fixes that axis, a str or None leaves it free
    (size >= 1). ValueError naming ``name`` otherwise."""
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {type(a).__name__}") from exc
    fixed_ok = arr.ndim == len(shape) and all(
        not isinstance(s, int) or s == n for s, n in zip(shape, arr.shape, strict=False))
    if not fixed_ok:
        raise ValueError(f"{name} must have shape {_shape_text(shape)}, got {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} is empty (shape {arr.shape}); it needs at least 1 row")
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"{name} contains a non-finite value at index {bad}: {arr[bad]}")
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


def finite_scalar(x, name: str) -> float:
    """x as a finite float (bool and text refused)."""
    if isinstance(x, bool | str | bytes):
        raise ValueError(f"{name} must be a number, got {x!r}")
    try:
        v = float(x)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {x!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


def integer(v, name: str, minimum: int | None = 1) -> int:
    """v as an int >= ``minimum`` (bool and non-integral numbers refused)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {v!r}")
    if minimum is not None and v < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {v!r}")
    return int(v)
