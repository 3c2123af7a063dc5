"""The `Problem` record: everything the learner needs to know about one benchmark system.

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

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Problem:
    """One benchmark system. Arrays are stored as tuples so the record is hashable and frozen."""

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
    #: ode(x, u) -> xdot with casadi operations only, so it works on SX, MX and DM alike.
    ode: Callable = field(compare=False, repr=False)
    #: energy(x) -> total mechanical energy (None where not meaningful).
    energy: Callable | None = field(default=None, compare=False, repr=False)
    #: physical constants, for display and provenance only.
    constants: tuple[tuple[str, float], ...] = ()
    description: str = ""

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
