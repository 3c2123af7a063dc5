"""Monte Carlo through the GP model: the closed loop's predicted states without moment matching.

The chance constraints (objective/constraints.py) are written on moment matching's one
Gaussian per step. A policy that swings up from most starts and fails from a few has a
bimodal closed loop, and that Gaussian puts almost no mass on the failures
(bench/results/constraints-calibration/). Sampling the same model shows them:

    x_0 ~ N(m0, S0);  u_t = pi(x_t + e_t), e_t ~ N(0, obs_noise_std^2 I);
    x_{t+1} = x_t + f_t,  f_t ~ N(mu(z_t), var(z_t) [+ sn^2]),  z_t = (inputs of x_t, u_t),

with mu, var the GP's posterior at the deterministic input z_t (paper Eq. 7), drawn
independently per step and output. Moment matching (Deisenroth et al. 2015;
blocks/gp_moments.py) makes the same independence assumption across steps; it differs only
by replacing each step's state distribution with a Gaussian. Without ``noise`` the draws
are of the latent f, as the moment-matched prediction (which carries no observation noise);
with it, of the GP's observed differences.
"""

from __future__ import annotations

import numpy as np

from ..policy.make import actions
from ..problems.base import Problem
from ..util.validate import integer


def gp_rollouts(problem: Problem, gp, policy, theta, n: int, rng: np.random.Generator,
                obs_noise_std=0.01, noise: bool = False,
                steps: int | None = None) -> np.ndarray:
    """States x_0..x_H (n, H+1, D0) of n closed-loop rollouts through ``gp`` (module
    docstring) under ``policy`` with parameters theta; ``obs_noise_std``: one std, or one
    per state (D0,); H = ``steps`` (default: the problem's horizon)."""
    n = integer(n, "n", minimum=1)
    H = problem.horizon if steps is None else integer(steps, "steps", minimum=1)
    sd = np.asarray(obs_noise_std, float)
    if sd.shape not in ((), (problem.n_state,)) or not np.all(np.isfinite(sd) & (sd >= 0)):
        raise ValueError(f"obs_noise_std must be a number >= 0 or {problem.n_state} of them, "
                         f"got {obs_noise_std!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    D0 = problem.n_state
    if gp.E != D0:
        raise ValueError(f"the GP has {gp.E} outputs, {problem.name!r} {D0} states")
    sn2 = gp.noise_variances if noise else 0.0
    out = np.empty((n, H + 1, D0))
    out[:, 0] = rng.multivariate_normal(problem.m0, problem.S0, size=n)
    for t in range(H):
        x = out[:, t]
        u = actions(problem, policy, theta, x + sd * rng.standard_normal(x.shape))
        mean, var = gp.predict(problem.gp_inputs(x, u))
        out[:, t + 1] = x + mean + np.sqrt(np.maximum(var, 0) + sn2) * rng.standard_normal(
            mean.shape)
    return out


def outside_shares(constraints, problem: Problem, states: np.ndarray) -> tuple[np.ndarray,
                                                                               float]:
    """For states (n, H+1, D0) of gp_rollouts: the share of the n rollouts outside the bounds
    of ``constraints`` (problems.ConstraintSet) at each step t = 1..H (H, ncon), and the share
    outside some bound at some step (a rollout's chance of a real violation)."""
    out = constraints.violations(problem.augment(states[:, 1:])) > 0  # (n, H, ncon)
    return out.mean(axis=0), float(out.any(axis=(1, 2)).mean())
