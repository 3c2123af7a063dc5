"""The true plant: accurate integration of a problem's ODE with zero-order-hold actions.

Shapes: D0 = problem.n_state, U = problem.n_actions, T = n_steps.

* ``step(problem, x, u)`` -> next true state (D0,) after one control interval dt.
* ``simulate(problem, x0, policy_fn, n_steps, rng)`` -> ``Rollout``; the policy sees the noisy
  observation, the recorded cost is that of the true state (scenarios.md, "Conventions").
* ``simulator(problem)`` -> the built-in rollout source ``collect(policy_fn, n_steps, rng)``:
  x0 ~ N(mu0, S0) from rng, then ``simulate`` (learning.learn's default; a Gymnasium env is
  the other source, envs.env_rollouts).
* ``random_policy(problem, rng)`` -> policy drawing actions uniformly in [-u_max, u_max].

The integrator is CasADi's CVODES with tight tolerances, built once per problem and cached.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .problems.base import Problem
from .util.validate import as_array, finite_scalar, integer

#: CVODES tolerances (the reference used RK45 with 1e-12).
ABSTOL = 1e-12
RELTOL = 1e-12
MAX_NUM_STEPS = 100_000

PolicyFn = Callable[[np.ndarray, int], np.ndarray]


@dataclass(frozen=True)
class Rollout:
    """One episode on the true plant.

    x_true (T+1, D0): true states, x_true[0] = x0.
    x_obs (T+1, D0): x_true + N(0, obs_noise_std^2) on every entry; what the policy saw.
    u (T, U): actions, u[t] held constant over [t dt, (t+1) dt].
    cost (T+1,): problem.cost(x_true), the real cost on the true state.
    """

    x_true: np.ndarray
    x_obs: np.ndarray
    u: np.ndarray
    cost: np.ndarray


@functools.lru_cache(maxsize=32)
def _integrator(problem: Problem, ode: Callable) -> ca.Function:
    # keyed by (problem, ode): equal settings with a different ODE function get their own entry
    x = ca.SX.sym("x", problem.n_state)
    u = ca.SX.sym("u", problem.n_actions)
    try:
        xdot = ca.SX(ode(x, u))
    except Exception as exc:  # the user's ODE: name it, keep its own message
        raise ValueError(f"Problem {problem.name!r}: ode(x, u) failed on CasADi symbols "
                         f"({type(exc).__name__}: {exc}); use casadi operations (ca.sin, "
                         "ca.vertcat, ...), not numpy") from exc
    if xdot.shape != (problem.n_state, 1):
        raise ValueError(f"Problem {problem.name!r}: ode(x, u) returned shape {xdot.shape}, "
                         f"expected ({problem.n_state}, 1) for the states {problem.state_names}")
    opts = {"abstol": ABSTOL, "reltol": RELTOL, "max_num_steps": MAX_NUM_STEPS}
    return ca.integrator(
        f"plant_{problem.name}", "cvodes", {"x": x, "p": u, "ode": xdot}, 0.0, problem.dt, opts
    )


def integrator(problem: Problem) -> ca.Function:
    """The cached CasADi integrator over one dt: inputs x0 (D0,), p = u (U,); output xf (D0,)."""
    if not isinstance(problem, Problem):
        raise ValueError(f"problem must be a Problem, got {type(problem).__name__}")
    if problem.ode is None:
        raise ValueError(f"Problem {problem.name!r} has no ODE (ode=None), so the built-in "
                         "plant cannot simulate it; learn it through a Gymnasium environment "
                         "(aepilco run --env ID, README 'Gymnasium')")
    return _integrator(problem, problem.ode)


def _step(F: ca.Function, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    try:
        xf = F(x0=x, p=u)["xf"]
    except RuntimeError as exc:
        raise RuntimeError(f"plant integration failed from x = {x} with u = {u}") from exc
    return np.asarray(xf, float).reshape(-1)


def step(problem: Problem, x, u) -> np.ndarray:
    """Next true state (D0,) from state x (D0,) with action u (U,) held for problem.dt."""
    F = integrator(problem)
    x = as_array(x, "x", (problem.n_state,))
    u = as_array(u, "u", (problem.n_actions,))
    return _step(F, x, u)


def simulate(
    problem: Problem,
    x0,
    policy_fn: PolicyFn,
    n_steps: int,
    rng: np.random.Generator,
    obs_noise_std: float = 0.01,
) -> Rollout:
    """Run policy_fn on the true plant for n_steps steps from the true state x0 (D0,).

    At each t the observation x_obs[t] = x_true[t] + noise is drawn from ``rng`` first, then
    u[t] = policy_fn(x_obs[t], t) (U,) is applied with zero-order hold for dt. Returns a Rollout
    with x_true, x_obs (n_steps+1, D0), u (n_steps, U), cost (n_steps+1,).
    """
    F = integrator(problem)
    D0, U = problem.n_state, problem.n_actions
    x = as_array(x0, "x0", (D0,))
    if not callable(policy_fn):
        raise ValueError(f"policy_fn must be callable, got {type(policy_fn).__name__}")
    n_steps = integer(n_steps, "n_steps")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    obs_noise_std = finite_scalar(obs_noise_std, "obs_noise_std")
    if obs_noise_std < 0:
        raise ValueError(f"obs_noise_std must be a finite number >= 0, got {obs_noise_std!r}")

    x_true = np.empty((n_steps + 1, D0))
    x_obs = np.empty((n_steps + 1, D0))
    u_all = np.empty((n_steps, U))
    x_true[0] = x
    for t in range(n_steps + 1):
        x_obs[t] = x_true[t] + obs_noise_std * rng.standard_normal(D0)
        if t == n_steps:
            break
        u = as_array(policy_fn(x_obs[t].copy(), t), f"policy action at t = {t}", (U,))
        u_all[t] = u
        x_true[t + 1] = _step(F, x_true[t], u)
    return Rollout(x_true=x_true, x_obs=x_obs, u=u_all, cost=problem.cost(x_true))


#: collect(policy_fn, n_steps, rng) -> Rollout of n_steps steps: a rollout source, which draws
#: the start state itself (from rng or its own generator).
Collect = Callable[[PolicyFn, int, np.random.Generator], Rollout]


def simulator(problem: Problem, obs_noise_std: float = 0.01) -> Collect:
    """The built-in rollout source: x0 = rng.multivariate_normal(mu0, S0) (D0,), then
    ``simulate(problem, x0, policy_fn, n_steps, rng, obs_noise_std)``. A problem without an
    ODE is refused here, before any rollout."""
    integrator(problem)

    def collect(policy_fn: PolicyFn, n_steps: int, rng: np.random.Generator) -> Rollout:
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        x0 = rng.multivariate_normal(problem.m0, problem.S0)
        return simulate(problem, x0, policy_fn, n_steps, rng, obs_noise_std)

    return collect


def random_policy(problem: Problem, rng: np.random.Generator) -> PolicyFn:
    """policy_fn(x_obs, t) -> action (U,) uniform in [-u_max, u_max], drawn afresh each call."""
    if not isinstance(problem, Problem):
        raise ValueError(f"problem must be a Problem, got {type(problem).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    u_max = np.asarray(problem.u_max, float)

    def policy_fn(x_obs: np.ndarray, t: int) -> np.ndarray:
        return rng.uniform(-u_max, u_max)

    return policy_fn


__all__ = ["Collect", "Rollout", "integrator", "random_policy", "simulate", "simulator",
           "step"]
