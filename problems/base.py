"""The `Problem` record: everything the learner needs to know about one system.

A user's own system is a `Problem` in the user's own file (README, "Your own system"); the
record checks itself on construction and names the offending field.

Layouts (see NOTATION.md):

* ODE state ``x`` (D0,), in the order of ``state_names``; angles unwrapped, radians.
* Augmented state ``y`` (D1,) = [x; sin a_1; cos a_1; sin a_2; cos a_2; ...] for the angle
  entries a_k = x[angle_idx[k]] (PILCO's interleaved order), D1 = D0 + 2 * n_angles.
* Policy input: ``y[policy_idx]`` = non-angle ODE states (in order) then all sin/cos pairs.
* GP dynamics input (D,) = [policy input; u], D = len(policy_idx) + U.
* GP targets (E,) = x_{t+1} - x_t for all ODE states, E = D0.
* Cost: d^2 = (y - z)^T Q (y - z) in the augmented state, Q = C^T C, with ``cost_C`` (K, D1)
  and ``cost_target`` z (D1,); c = 1 - exp(-d^2 / (2 sigma_c^2)) averaged over ``cost_widths``.
"""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..util.validate import as_array, finite_scalar, integer
from .constraints import ConstraintSet, canonical_spec, resolve_constraints


@dataclass(frozen=True)
class Problem:
    """One system. Sequences are stored as tuples of floats (lists and arrays are accepted),
    so the record is hashable and frozen; the graphs and the plant are cached by it."""

    name: str
    state_names: tuple[str, ...]
    angle_idx: tuple[int, ...]
    action_names: tuple[str, ...]
    u_max: tuple[float, ...]
    dt: float
    horizon: int
    mu0: tuple[float, ...]
    s0_std: tuple[float, ...]
    cost_C: tuple[tuple[float, ...], ...]
    cost_target: tuple[float, ...]
    cost_widths: tuple[float, ...]
    n_centres: int
    n_inducing: int
    #: ode(x, u) -> xdot with casadi operations only, so it works on SX, MX and DM alike;
    #: None: no model of the plant, so the system is learnt only through a Gymnasium
    #: environment (README, "Gymnasium"), and plant.simulate refuses it.
    ode: Callable | None = field(compare=False, repr=False)
    #: energy(x) -> total mechanical energy (None where not meaningful).
    energy: Callable | None = field(default=None, compare=False, repr=False)
    #: physical constants, for display and provenance only.
    constants: tuple[tuple[str, float], ...] = ()
    description: str = ""
    #: AEPILCO's fixed exploration weight for this system (the built-in systems: the paper's
    #: section 4.3 values); None: ``--method aepilco`` then needs an explicit ``--alpha``.
    default_alpha: float | None = None
    #: draw(x) -> points (k, 2) of the mechanism at ODE state x (D0,), joined by lines in the
    #: rollout animation; None: no animation (every other figure is still drawn).
    draw: Callable | None = field(default=None, compare=False, repr=False)
    #: The system's state limits, (state, lo, hi[, label]) each (problems/constraints.py):
    #: what a constrained run keeps within by default (LearnerConfig.constraints = None).
    constraints: tuple = ()
    #: Where the record was loaded from (a built-in name, FILE.py:NAME or module:ATTR), so a
    #: run folder can find it again; set by problems.load_problem.
    source: str = field(default="", compare=False)

    def __post_init__(self):
        _check(self)

    def settings(self) -> dict:
        """Every compared field (not the functions, not ``source``) as JSON-friendly values:
        what a run folder stores to recognise the system when it loads it again."""
        out = {}
        for f in dataclasses.fields(self):
            if f.name == "constraints" and not self.constraints:
                continue  # absent as in folders saved before the field existed
            if f.compare:
                v = getattr(self, f.name)
                out[f.name] = [list(r) if isinstance(r, tuple) else r for r in v] \
                    if isinstance(v, tuple) else v
        return out

    # ---- derived sizes and index sets -------------------------------------------------
    @property
    def n_state(self) -> int:
        """D0, the ODE state dimension."""
        return len(self.state_names)

    @property
    def n_actions(self) -> int:
        """U, the action dimension."""
        return len(self.action_names)

    @property
    def n_aug(self) -> int:
        """D1 = D0 + 2 * n_angles, the augmented state dimension."""
        return self.n_state + 2 * len(self.angle_idx)

    @property
    def policy_idx(self) -> tuple[int, ...]:
        """Indices into the augmented state y that the policy (and the GP) sees."""
        plain = [i for i in range(self.n_state) if i not in self.angle_idx]
        return tuple(plain) + tuple(range(self.n_state, self.n_aug))

    @property
    def n_policy_in(self) -> int:
        """P, the policy input dimension."""
        return len(self.policy_idx)

    @property
    def n_gp_in(self) -> int:
        """D, the GP input dimension (policy inputs then actions)."""
        return self.n_policy_in + self.n_actions

    @property
    def S0(self) -> np.ndarray:
        """Initial state covariance (D0, D0), diagonal."""
        return np.diag(np.asarray(self.s0_std, float) ** 2)

    @property
    def m0(self) -> np.ndarray:
        """Initial state mean (D0,)."""
        return np.asarray(self.mu0, float)

    def constraint_set(self, specs=None) -> ConstraintSet:
        """``specs`` (default: the system's own ``constraints``) resolved against this
        system's states (problems/constraints.py)."""
        specs = self.constraints if specs is None else specs
        return resolve_constraints(specs, self.state_names, self.n_aug)

    def cost_Q(self) -> np.ndarray:
        """Q = C^T C (D1, D1) of the cost's squared distance in the augmented state."""
        C = np.asarray(self.cost_C, float)
        return C.T @ C

    def augment(self, x: np.ndarray) -> np.ndarray:
        """Deterministic augmentation of states (..., D0) -> (..., D1)."""
        x = np.asarray(x, float)
        parts = [x]
        for i in self.angle_idx:
            parts += [np.sin(x[..., i : i + 1]), np.cos(x[..., i : i + 1])]
        return np.concatenate(parts, axis=-1)

    def gp_inputs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """GP input rows (..., D) from states (..., D0) and actions (..., U)."""
        y = self.augment(x)
        return np.concatenate([y[..., list(self.policy_idx)], np.asarray(u, float)], axis=-1)

    def cost(self, x: np.ndarray) -> np.ndarray:
        """Deterministic saturating cost of states (..., D0), averaged over the widths."""
        d = (self.augment(x) - np.asarray(self.cost_target)) @ np.asarray(self.cost_C).T
        d2 = np.sum(d * d, axis=-1)
        return np.mean([1.0 - np.exp(-d2 / (2.0 * w * w)) for w in self.cost_widths], axis=0)


# ---- checks run on construction -------------------------------------------------------------
def _floats(p: Problem, name: str, shape: tuple, lo: float | None = None,
            strict: bool = False) -> None:
    """Field ``name`` as finite floats of ``shape`` (util.validate), each > lo or >= lo;
    stored back as (nested) tuples."""
    arr = as_array(getattr(p, name), f"Problem {p.name!r}: {name}", shape)
    if lo is not None and np.any(arr <= lo if strict else arr < lo):
        raise ValueError(f"Problem {p.name!r}: every entry of {name} must be "
                         f"{'>' if strict else '>='} {lo}, got {getattr(p, name)!r}")
    object.__setattr__(p, name, tuple(tuple(float(v) for v in r) for r in arr)
                       if arr.ndim == 2 else tuple(float(v) for v in arr))


def _names(p: Problem, name: str) -> None:
    vals = getattr(p, name)
    if isinstance(vals, str) or not vals or not all(isinstance(v, str) for v in vals):
        raise ValueError(f"Problem {p.name!r}: {name} must be a non-empty sequence of strings, "
                         f"got {vals!r}")
    object.__setattr__(p, name, tuple(vals))


def _check(p: Problem) -> None:
    if not isinstance(p.name, str) or not p.name.isidentifier():
        raise ValueError(f"Problem name must be an identifier (letters, digits, _), got "
                         f"{p.name!r}: it names files, folders and generated C functions")
    where = f"Problem {p.name!r}:"
    _names(p, "state_names")
    _names(p, "action_names")
    D0, U = len(p.state_names), len(p.action_names)
    idx = p.angle_idx
    if isinstance(idx, str) or not all(isinstance(i, numbers.Integral)
                                       and not isinstance(i, bool) for i in idx):
        raise ValueError(f"{where} angle_idx must be a sequence of integers, got {idx!r}")
    bad = [int(i) for i in idx if not 0 <= i < D0]
    if bad:
        raise ValueError(f"{where} angle_idx {tuple(idx)} has {bad} out of range for {D0} "
                         f"states {p.state_names}")
    if len(set(idx)) != len(idx):
        raise ValueError(f"{where} angle_idx {tuple(idx)} repeats an index")
    object.__setattr__(p, "angle_idx", tuple(int(i) for i in idx))
    D1 = D0 + 2 * len(p.angle_idx)  # the augmented state: every cost row has this width
    _floats(p, "u_max", (U,), 0.0, strict=True)
    object.__setattr__(p, "dt", finite_scalar(p.dt, f"{where} dt"))
    if p.dt <= 0:
        raise ValueError(f"{where} dt must be > 0, got {p.dt}")
    object.__setattr__(p, "horizon", integer(p.horizon, f"{where} horizon"))
    _floats(p, "mu0", (D0,))
    _floats(p, "s0_std", (D0,), 0.0)
    width = np.shape(p.cost_C)[1:]
    if width and width != (D1,):
        raise ValueError(f"{where} cost_C has width {width[0]}, expected {D1} (the augmented "
                         f"state: {D0} states + sin, cos of {len(p.angle_idx)} angles)")
    _floats(p, "cost_C", ("K", D1))
    _floats(p, "cost_target", (D1,))
    _floats(p, "cost_widths", ("n",), 0.0, strict=True)
    object.__setattr__(p, "n_centres", integer(p.n_centres, f"{where} n_centres"))
    object.__setattr__(p, "n_inducing", integer(p.n_inducing, f"{where} n_inducing"))
    for name in ("ode", "energy", "draw"):
        f = getattr(p, name)
        if not (f is None or callable(f)):
            raise ValueError(f"{where} {name} must be a function or None, got {f!r}")
    try:
        consts = tuple((str(k), finite_scalar(v, f"{where} constant {k!r}"))
                       for k, v in p.constants)
    except TypeError:
        raise ValueError(f"{where} constants must be (name, number) pairs, "
                         f"got {p.constants!r}") from None
    object.__setattr__(p, "constants", consts)
    if p.default_alpha is not None:
        finite_scalar(p.default_alpha, f"{where} default_alpha")
    if isinstance(p.constraints, str) or not isinstance(p.constraints, tuple | list):
        raise ValueError(f"{where} constraints must be a sequence of (state, lo, hi), got "
                         f"{p.constraints!r}")
    specs = tuple(canonical_spec(c, f"{where} constraint") for c in p.constraints)
    resolve_constraints(specs, p.state_names, D1, f"{where} constraint")
    object.__setattr__(p, "constraints", specs)
