"""The linear policy u = u_max (9 sin v + sin 3v) / 8 with v = W y + b (y: policy inputs).

theta = [W (U, P) row-major; b (U,)]. Its moments at a Gaussian input are exact: v is
Gaussian with mean W m + b and covariance W S W^T, then the squashing of blocks/squash.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..blocks.squash import squashed


@dataclass(frozen=True)
class LinearPolicy:
    """Linear policy u = squash(W x + b); theta = [W (U,P) row-major; b (U,)]."""

    P: int
    U: int
    u_max: tuple[float, ...]

    @classmethod
    def for_problem(cls, problem) -> LinearPolicy:
        """The linear policy on ``problem``'s policy inputs."""
        return cls(problem.n_policy_in, problem.n_actions, tuple(problem.u_max))

    @property
    def n_params(self) -> int:
        return self.U * self.P + self.U

    def split(self, theta):
        """theta (n_params,) -> W (U, P), b (U,); MX or numpy."""
        k = self.U * self.P
        if isinstance(theta, np.ndarray):
            return theta[:k].reshape(self.U, self.P), theta[k:]
        return ca.reshape(theta[:k], self.P, self.U).T, theta[k:]

    def prepare(self, theta):
        """Per-evaluation data [W (U,P), b (U,)] from theta (MX)."""
        return list(self.split(theta))

    def data_shapes(self):
        return [(self.U, self.P), (self.U, 1)]

    data_names = ("pol_W", "pol_b")

    def moments(self, m, S, data, backend: str = "graph"):
        """Moments of u at x ~ N(m (P,), S (P,P)): M (U,), S_y (U,U), C (P,U)."""
        W, b = data
        return squashed(W @ m + b, W @ S @ W.T, W.T, self.u_max)

    def evaluate(self, theta: np.ndarray, Xp: np.ndarray) -> np.ndarray:
        """Deterministic squashed actions (k, U) at policy inputs Xp (k, P), in numpy."""
        W, b = self.split(np.asarray(theta, float))
        v = np.atleast_2d(Xp) @ W.T + b
        return np.asarray(self.u_max) * (9 * np.sin(v) + np.sin(3 * v)) / 8

    def initial_params(self, problem, rng: np.random.Generator) -> np.ndarray:
        """theta ~ 0.1 N(0, I)."""
        return 0.1 * rng.standard_normal(self.n_params)
