"""A learned policy as plain tables, evaluated with numpy alone (what an export ships).

The input map turns an ODE state x (D0,) into the P policy inputs y: one term per input,
("x", i) for x_i itself, ("sin", i) / ("cos", i) for the sine / cosine of angle x_i, in the
order of ``problem.policy_idx`` (non-angle states, then sin, cos of each angle).

Tables (float arrays), with v (U,) the unsquashed output and u = u_max (9 sin v + sin 3v) / 8:

* kind "rbf": ``beta`` (U, nc) the solved weights, ``lengthscales`` (U, P), ``centres_scaled``
  (U, nc, P) the centres divided by the length-scales of each action;
  v_a = sum_i beta[a, i] exp(-|y / lengthscales[a] - centres_scaled[a, i]|^2 / 2).
* kind "linear": ``W`` (U, P), ``b`` (U,); v = W y + b.

The arithmetic is that of ``RBFPolicy.evaluate`` / ``LinearPolicy.evaluate`` step for step,
so a table gives the same actions as the policy it was made from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..problems.base import Problem
from ..util.validate import as_array
from .linear import LinearPolicy
from .rbf import RBFPolicy

#: Input terms of the input map: the state itself, its sine, its cosine.
INPUT_FNS = ("x", "sin", "cos")


def input_map(problem: Problem) -> tuple[tuple[str, int], ...]:
    """The input map (P terms) of ``problem``: ("x", i), or ("sin"|"cos", angle index)."""
    D0, terms = problem.n_state, []
    for j in problem.policy_idx:
        if j < D0:
            terms.append(("x", j))
        else:
            k, c = divmod(j - D0, 2)
            terms.append(("cos" if c else "sin", problem.angle_idx[k]))
    return tuple(terms)


def table_shapes(kind: str, P: int, U: int, nc: int | None) -> dict[str, tuple[int, ...]]:
    """The arrays a table of ``kind`` holds, with their shapes."""
    if kind == "rbf":
        return {"beta": (U, nc), "lengthscales": (U, P), "centres_scaled": (U, nc, P)}
    if kind == "linear":
        return {"W": (U, P), "b": (U,)}
    raise ValueError(f"policy kind must be 'rbf' or 'linear', got {kind!r}")


@dataclass(frozen=True)
class PolicyTable:
    """u = pi(x) from tables: ``table(X)`` gives actions (k, U) at ODE states X (k, D0).

    Checks itself on construction (ValueError naming the field)."""

    kind: str
    n_state: int  # D0
    inputs: tuple[tuple[str, int], ...]  # the input map, P terms
    u_max: tuple[float, ...]  # (U,)
    arrays: dict  # name -> float array, as table_shapes says

    def __post_init__(self):
        inputs = tuple((str(f), int(i)) for f, i in self.inputs)
        bad = [t for t in inputs if t[0] not in INPUT_FNS or not 0 <= t[1] < self.n_state]
        if bad or not inputs:
            raise ValueError(f"input map: each term must be (one of {INPUT_FNS}, a state "
                             f"index in 0..{self.n_state - 1}), got {bad or 'no terms'}")
        u_max = as_array(self.u_max, "u_max", ("U",))
        if np.any(u_max <= 0):
            raise ValueError(f"u_max must be > 0, got {tuple(u_max)}")
        beta = self.arrays.get("beta")
        nc = np.shape(beta)[-1] if self.kind == "rbf" and np.ndim(beta) == 2 else None
        want = table_shapes(self.kind, len(inputs), len(u_max), nc)
        if set(self.arrays) != set(want):
            raise ValueError(f"a {self.kind!r} table holds the arrays {sorted(want)}, "
                             f"got {sorted(self.arrays)}")
        arrays = {k: np.ascontiguousarray(as_array(self.arrays[k], k, s)) for k, s in
                  want.items()}
        object.__setattr__(self, "inputs", inputs)
        object.__setattr__(self, "u_max", tuple(float(v) for v in u_max))
        object.__setattr__(self, "arrays", arrays)

    @classmethod
    def from_policy(cls, problem: Problem, policy, theta) -> PolicyTable:
        """The table of ``policy`` (RBFPolicy or LinearPolicy) with parameters theta."""
        theta = as_array(theta, "theta", (policy.n_params,))
        if isinstance(policy, RBFPolicy):
            centres, _, log_ls = policy.split(theta)
            ell = np.stack([np.exp(log_ls[:, a]) for a in range(policy.U)])
            arrays = {"beta": policy.weights(theta).T, "lengthscales": ell,
                      "centres_scaled": np.stack([centres / e for e in ell])}
            kind = "rbf"
        elif isinstance(policy, LinearPolicy):
            W, b = policy.split(theta)
            arrays, kind = {"W": W, "b": b}, "linear"
        else:
            raise ValueError(f"no table for a policy of type {type(policy).__name__}")
        return cls(kind, problem.n_state, input_map(problem), tuple(policy.u_max), arrays)

    @property
    def n_actions(self) -> int:
        """U."""
        return len(self.u_max)

    @property
    def n_centres(self) -> int | None:
        """nc of an RBF table; None for a linear one."""
        return self.arrays["beta"].shape[1] if self.kind == "rbf" else None

    def policy_inputs(self, X: np.ndarray) -> np.ndarray:
        """Policy inputs Y (k, P) at states X (k, D0)."""
        fns = {"x": lambda c: c, "sin": np.sin, "cos": np.cos}
        # column-major, the layout of RunPolicy's fancy-indexed inputs: numpy's sums then run
        # in the same order, and the actions agree bit for bit
        return np.stack([fns[f](X[:, i]) for f, i in self.inputs]).T

    def __call__(self, X) -> np.ndarray:
        """Actions (k, U) at ODE states X (k, D0) or (D0,) (then still (1, U))."""
        X = np.atleast_2d(as_array(X, "x", (self.n_state,) if np.ndim(X) == 1
                                   else ("k", self.n_state)))
        Y = self.policy_inputs(X)
        t = self.arrays
        if self.kind == "linear":
            V = Y @ t["W"].T + t["b"]
        else:
            V = np.empty((len(Y), self.n_actions))
            for a in range(self.n_actions):
                Zx = Y / t["lengthscales"][a]
                d2 = ((Zx[:, None] - t["centres_scaled"][a][None]) ** 2).sum(-1)
                V[:, a] = np.exp(-0.5 * d2) @ t["beta"][a]
        return np.asarray(self.u_max) * (9 * np.sin(V) + np.sin(3 * V)) / 8
