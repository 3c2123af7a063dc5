"""Policies with exact output moments, each followed by the squashing of squash.py.

A policy object knows how theta (1-D) is packed, what it precomputes once per objective
evaluation (``prepare``: e.g. the RBF weights, an nc x nc solve that does not depend on the
state), and the moments of its squashed output at a Gaussian input (``moments``).

RBF policy (paper Eqs 18-19): the posterior mean of a GP with signal variance 1 and noise
std 0.01 whose "training set" (centres, targets) and length-scales are the parameters.
theta = [centres (nc, P) row-major; targets (nc, U) row-major; log length-scales (P, U) row-major].
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .gp_moments import gp_moments_expr
from .squash import squash_function

#: Fixed noise std of the RBF policy's GP (the original package's value).
POLICY_NOISE_STD = 0.01


def _squashed(Mv, Sv, Cv, u_max):
    Mu, Su, Cu = squash_function(tuple(u_max))(Mv, Sv)
    return Mu, Su, Cv @ Cu


@dataclass(frozen=True)
class RBFPolicy:
    """RBF network policy on P inputs with U outputs and nc shared centres."""

    P: int
    U: int
    nc: int
    u_max: tuple[float, ...]
    linsol: str = "ldl"  # 'csparsecholesky' gives wrong gradients (casadi-notes.md)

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

    def moments(self, m, S, data, kernel=None):
        """Moments of u at x ~ N(m (P,), S (P,P)): M (U,), S_y (U,U), C (P,U)."""
        centres, beta, hyp = data
        Mv, Sv, Cv = gp_moments_expr(m, S, centres, beta, hyp, None, kernel=kernel)
        return _squashed(Mv, Sv, Cv, self.u_max)

    def evaluate(self, theta: np.ndarray, Xp: np.ndarray) -> np.ndarray:
        """Deterministic squashed actions (k, U) at policy inputs Xp (k, P), in numpy."""
        centres, targets, log_ls = self.split(np.asarray(theta, float))
        Xp = np.atleast_2d(Xp)
        out = np.empty((len(Xp), self.U))
        for a in range(self.U):
            ell = np.exp(log_ls[:, a])
            Zc, Zx = centres / ell, Xp / ell
            K = np.exp(-0.5 * ((Zc[:, None] - Zc[None]) ** 2).sum(-1))
            beta = np.linalg.solve(K + POLICY_NOISE_STD**2 * np.eye(self.nc), targets[:, a])
            v = np.exp(-0.5 * ((Zx[:, None] - Zc[None]) ** 2).sum(-1)) @ beta
            out[:, a] = self.u_max[a] * (9 * np.sin(v) + np.sin(3 * v)) / 8
        return out

    def initial_params(self, rng: np.random.Generator, centre_samples: np.ndarray,
                       log_ls: np.ndarray | None = None) -> np.ndarray:
        """Centres = given samples (nc, P); targets 0.1 N(0,1); log length-scales (P,U)."""
        targets = 0.1 * rng.standard_normal((self.nc, self.U))
        if log_ls is None:
            log_ls = np.zeros((self.P, self.U))
        return self.pack(centre_samples, targets, np.broadcast_to(
            np.asarray(log_ls, float).reshape(self.P, -1), (self.P, self.U)))


@dataclass(frozen=True)
class LinearPolicy:
    """Linear policy u = squash(W x + b); theta = [W (U,P) row-major; b (U,)]."""

    P: int
    U: int
    u_max: tuple[float, ...]

    @property
    def n_params(self) -> int:
        return self.U * self.P + self.U

    def split(self, theta):
        k = self.U * self.P
        if isinstance(theta, np.ndarray):
            return theta[:k].reshape(self.U, self.P), theta[k:]
        return ca.reshape(theta[:k], self.P, self.U).T, theta[k:]

    def prepare(self, theta):
        return list(self.split(theta))

    def data_shapes(self):
        return [(self.U, self.P), (self.U, 1)]

    data_names = ("pol_W", "pol_b")

    def moments(self, m, S, data, kernel=None):
        W, b = data
        return _squashed(W @ m + b, W @ S @ W.T, W.T, self.u_max)

    def initial_params(self, rng: np.random.Generator, *_args, **_kw) -> np.ndarray:
        return 0.1 * rng.standard_normal(self.n_params)
