"""State constraints as declared (per system or per run) and as resolved against a system.

A constraint bounds s_t = a^T y_t, a linear map of the augmented state y_t (D1,) (see
base.py for its layout), at every predicted step t = 1..H:

    lo <= s_t <= hi,   lo < hi finite.

Declared as a tuple ``(state, lo, hi)`` or ``(state, lo, hi, label)``, where ``state`` is

* a state name (``"x"``): s_t = x_t[that state], labelled by the name;
* an index into the ODE state (``0``), labelled by that state's name;
* weights (D1,) over the augmented state, e.g. the cart-pole tip's horizontal position
  x + l sin th as ``(1, 0, 0, 0, l, 0)``; give a label (default ``"a.y"``).

A one-sided limit is a two-sided one with a far bound. ``resolve_constraints`` turns the
declarations into a ``ConstraintSet`` of arrays; the risk level and the predicted margins
belong to the objective (objective/constraints.py).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ConstraintSet:
    """ncon resolved constraints lo_j <= a_j^T y_t <= hi_j (tuples, so the set is hashable)."""

    weights: tuple[tuple[float, ...], ...]  # (ncon, D1): row j is a_j
    lo: tuple[float, ...]  # (ncon,)
    hi: tuple[float, ...]  # (ncon,)
    labels: tuple[str, ...]  # (ncon,) names for records and figures

    @property
    def n(self) -> int:
        """ncon, the number of constraints."""
        return len(self.lo)

    @property
    def A(self) -> np.ndarray:
        """(ncon, D1) weights."""
        return np.array(self.weights, float)

    def values(self, y: np.ndarray) -> np.ndarray:
        """s = A y for augmented states y (..., D1) -> (..., ncon)."""
        return np.asarray(y, float) @ self.A.T

    def violations(self, y: np.ndarray) -> np.ndarray:
        """How far each s leaves its interval, max(0, lo - s, s - hi): (..., ncon), 0 inside."""
        s = self.values(y)
        lo, hi = np.array(self.lo), np.array(self.hi)
        return np.maximum(0.0, np.maximum(lo - s, s - hi))


def canonical_spec(spec, where: str = "constraint") -> tuple:
    """One declaration as (state, lo, hi) or (weights, lo, hi, label) with floats and tuples,
    checked for form only (the state's existence needs the system: resolve_constraints).
    ValueError naming the declaration otherwise."""
    if isinstance(spec, str) or not isinstance(spec, Sequence) or len(spec) not in (3, 4):
        raise ValueError(f"{where} must be (state, lo, hi) or (state, lo, hi, label), got "
                         f"{spec!r}")
    state, lo, hi = spec[0], spec[1], spec[2]
    if isinstance(state, bool):
        raise ValueError(f"{where} {spec!r}: the state must be a name, an index or weights")
    if isinstance(state, numbers.Integral):
        state = int(state)
    elif not isinstance(state, str):
        try:
            state = tuple(float(v) for v in state)
        except (TypeError, ValueError):
            raise ValueError(f"{where} {spec!r}: the state must be a name, an index or "
                             "weights over the augmented state") from None
        if not state or not all(math.isfinite(v) for v in state) or not any(state):
            raise ValueError(f"{where} {spec!r}: weights must be finite and not all zero")
    try:
        lo, hi = float(lo), float(hi)
    except (TypeError, ValueError):
        raise ValueError(f"{where} {spec!r}: lo and hi must be numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"{where} {spec!r}: lo and hi must be finite (give a far bound for a "
                         "one-sided limit)")
    if not lo < hi:
        raise ValueError(f"{where} {spec!r}: lo must be below hi, got lo = {lo:g}, "
                         f"hi = {hi:g}")
    if len(spec) == 4:
        if not isinstance(spec[3], str) or not spec[3]:
            raise ValueError(f"{where} {spec!r}: the label must be a non-empty string")
        return (state, lo, hi, spec[3])
    return (state, lo, hi)


def resolve_constraints(specs, state_names: Sequence[str], n_aug: int,
                        where: str = "constraint") -> ConstraintSet:
    """Declarations (module docstring) of a system with ``state_names`` (D0) and augmented
    dimension ``n_aug`` (D1) -> ConstraintSet; ValueError naming an unknown state, an index
    out of range or weights of the wrong length."""
    if isinstance(specs, str) or not isinstance(specs, Sequence):
        raise ValueError(f"{where}s must be a sequence of (state, lo, hi), got {specs!r}")
    rows, lo, hi, labels = [], [], [], []
    D0 = len(state_names)
    for spec in specs:
        state, a, b, *label = canonical_spec(spec, where)
        w = np.zeros(n_aug)
        if isinstance(state, str):
            if state not in state_names:
                raise ValueError(f"{where} {spec!r}: unknown state {state!r}; the states are "
                                 f"{', '.join(state_names)}")
            w[state_names.index(state)] = 1.0
            name = state
        elif isinstance(state, int):
            if not 0 <= state < D0:
                raise ValueError(f"{where} {spec!r}: state index {state} out of range for "
                                 f"{D0} states ({', '.join(state_names)})")
            w[state] = 1.0
            name = state_names[state]
        else:
            if len(state) != n_aug:
                raise ValueError(f"{where} {spec!r}: {len(state)} weights, expected {n_aug} "
                                 "(the augmented state)")
            w[:] = state
            name = "a.y"
        rows.append(tuple(float(v) for v in w))
        lo.append(a)
        hi.append(b)
        labels.append(label[0] if label else name)
    return ConstraintSet(tuple(rows), tuple(lo), tuple(hi), tuple(labels))
