"""The RBF policy (paper Eqs 18-19), squashed: u = u_max (9 sin v + sin 3v) / 8.

v is the posterior mean of a GP with signal variance 1 and noise std 0.01 whose "training set"
(centres, targets) and length-scales are the parameters:
theta = [centres (nc, P) row-major; targets (nc, U) row-major; log length-scales (P, U) row-major].
The weights beta = (K + 0.01^2 I)^-1 targets are an nc x nc solve that does not depend on the
state, so ``prepare`` forms them once per objective evaluation; ``weights`` is the same solve in
numpy for deterministic actions and the C export.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..blocks.gp_moments import gp_moments_expr
from ..blocks.squash import squashed

#: Fixed noise std of the RBF policy's GP (the original package's value).
POLICY_NOISE_STD = 0.01


def sample_centres(problem, n: int, rng: np.random.Generator) -> np.ndarray:
    """n RBF centres (n, P): samples of x0 ~ N(mu0, S0), augmented, at the policy inputs."""
    x = rng.multivariate_normal(problem.m0, problem.S0, size=n)
    return problem.augment(x)[:, list(problem.policy_idx)]


def default_log_lengthscales(problem) -> np.ndarray:
    """Initial RBF log length-scales (P,): 1 on plain states, 0.7 on sin/cos (the reference's
    cart-pole choice, generalised)."""
    n_plain = problem.n_state - len(problem.angle_idx)
    return np.log(np.r_[np.ones(n_plain), 0.7 * np.ones(2 * len(problem.angle_idx))])


@dataclass(frozen=True)
class RBFPolicy:
    """RBF network policy on P inputs with U outputs and nc shared centres."""

    P: int
    U: int
    nc: int
    u_max: tuple[float, ...]
    linsol: str = "ldl"  # 'csparsecholesky' gives wrong gradients (casadi-notes.md)

    @classmethod
    def for_problem(cls, problem, n_centres: int | None = None) -> RBFPolicy:
        """The RBF policy on ``problem``'s policy inputs, with its n_centres unless given."""
        nc = problem.n_centres if n_centres is None else n_centres
        return cls(problem.n_policy_in, problem.n_actions, int(nc), tuple(problem.u_max))

    @property
    def n_params(self) -> int:
        return self.nc * self.P + self.nc * self.U + self.P * self.U

    def split(self, theta):
        """theta (n_params,) -> centres (nc,P), targets (nc,U), log_ls (P,U); MX or numpy."""
        nc, P, U = self.nc, self.P, self.U
        i1, i2 = nc * P, nc * P + nc * U
        if isinstance(theta, np.ndarray):
            return (theta[:i1].reshape(nc, P), theta[i1:i2].reshape(nc, U),
                    theta[i2:].reshape(P, U))
        # casadi reshape is column-major: reshape to the transpose then transpose back
        return (ca.reshape(theta[:i1], P, nc).T, ca.reshape(theta[i1:i2], U, nc).T,
                ca.reshape(theta[i2:], U, P).T)

    def pack(self, centres, targets, log_ls) -> np.ndarray:
        """Inverse of ``split`` for numpy arrays; validates shapes."""
        shapes = {"centres": (self.nc, self.P), "targets": (self.nc, self.U),
                  "log_lengthscales": (self.P, self.U)}
        arrs = []
        for (name, shape), a in zip(shapes.items(), (centres, targets, log_ls), strict=True):
            a = np.asarray(a, float)
            if a.shape != shape and not (name == "log_lengthscales" and a.shape == (self.P,)
                                         and self.U == 1):
                raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} contains non-finite values")
            arrs.append(a.reshape(-1))
        return np.concatenate(arrs)

    def prepare(self, theta):
        """Per-evaluation data [centres (nc,P), beta (nc,U), hyp (P+2,U)] from theta (MX)."""
        centres, targets, log_ls = self.split(theta)
        onesc = ca.DM.ones(self.nc, 1)
        betas = []
        for a in range(self.U):
            Z = centres @ ca.diag(ca.exp(-log_ls[:, a]))
            sq = ca.sum2(Z * Z)
            d2 = sq @ onesc.T + onesc @ sq.T - 2 * (Z @ Z.T)
            K = ca.exp(-d2 / 2) + POLICY_NOISE_STD**2 * ca.DM.eye(self.nc)
            betas.append(ca.solve(K, targets[:, a], self.linsol))
        hyp = ca.vertcat(log_ls, ca.DM.zeros(1, self.U),
                         np.log(POLICY_NOISE_STD) * ca.DM.ones(1, self.U))
        return [centres, ca.horzcat(*betas), hyp]

    def data_shapes(self):
        return [(self.nc, self.P), (self.nc, self.U), (self.P + 2, self.U)]

    data_names = ("pol_centres", "pol_beta", "pol_hyp")

    def moments(self, m, S, data, backend: str = "graph"):
        """Moments of u at x ~ N(m (P,), S (P,P)): M (U,), S_y (U,U), C (P,U)."""
        centres, beta, hyp = data
        Mv, Sv, Cv = gp_moments_expr(m, S, centres, beta, hyp, None, backend=backend)
        return squashed(Mv, Sv, Cv, self.u_max)

    def weights(self, theta: np.ndarray) -> np.ndarray:
        """beta (nc, U): the RBF weights of theta, (K_a + 0.01^2 I)^-1 targets_a, in numpy."""
        centres, targets, log_ls = self.split(np.asarray(theta, float))
        beta = np.empty((self.nc, self.U))
        for a in range(self.U):
            Zc = centres / np.exp(log_ls[:, a])
            K = np.exp(-0.5 * ((Zc[:, None] - Zc[None]) ** 2).sum(-1))
            beta[:, a] = np.linalg.solve(K + POLICY_NOISE_STD**2 * np.eye(self.nc),
                                         targets[:, a])
        return beta

    def evaluate(self, theta: np.ndarray, Xp: np.ndarray) -> np.ndarray:
        """Deterministic squashed actions (k, U) at policy inputs Xp (k, P), in numpy."""
        centres, _, log_ls = self.split(np.asarray(theta, float))
        beta = self.weights(theta)
        Xp = np.atleast_2d(Xp)
        out = np.empty((len(Xp), self.U))
        for a in range(self.U):
            ell = np.exp(log_ls[:, a])
            Zc, Zx = centres / ell, Xp / ell
            w = np.ascontiguousarray(beta[:, a])  # a strided vector changes BLAS's rounding
            v = np.exp(-0.5 * ((Zx[:, None] - Zc[None]) ** 2).sum(-1)) @ w
            out[:, a] = self.u_max[a] * (9 * np.sin(v) + np.sin(3 * v)) / 8
        return out

    def initial_params(self, problem, rng: np.random.Generator) -> np.ndarray:
        """Centres sampled from the start distribution (``sample_centres``), targets
        0.1 N(0, 1), log length-scales ``default_log_lengthscales`` for every output."""
        centres = sample_centres(problem, self.nc, rng)
        targets = 0.1 * rng.standard_normal((self.nc, self.U))
        log_ls = default_log_lengthscales(problem)
        return self.pack(centres, targets, np.broadcast_to(
            np.asarray(log_ls, float).reshape(self.P, -1), (self.P, self.U)))
