"""IPOPT on the chance-constrained policy search (objective/constraints.py):

    min_theta J(theta)   s.t.   g_jt(theta) >= LBG   for every constraint j and step t,

g the scaled margins (units of each constraint's half-width). IPOPT runs with a
limited-memory Hessian, as the unconstrained search does (optimizer._ipopt).

One evaluation of the graph per request: IPOPT asks for f and g at a point separately, and
for grad f and the Jacobian of g separately; ``Evaluations`` answers f and g from one forward
pass (Objective.constraint_values) and grad f and dg/dtheta from one forward-and-reverse pass
(Objective.constraint_derivs), each cached for the last point asked. Both reach IPOPT through
a casadi.Callback whose Jacobian is another Callback, so CasADi builds no derivative graph of
its own.

Start: the previous policy (warm start). If it violates a predicted bound (the new model
predicts differently), a feasibility-restoring start first: BFGS (bfgs-wp) on
P_s = sum max(0, RESTORE_SHIFT - g)^2 alone, ended as soon as P_s = 0 (every scaled margin
>= RESTORE_SHIFT) or after RESTORE_MAX line searches; a descent from the previous policy that
stops at the first feasible point changes that policy no more than it must. IPOPT then starts
from the restored point (or, if none was feasible, from the least-violating one: IPOPT's own
restoration phase takes over).

Returned point: the lowest J among the iterates whose margins are all >= 0 (IPOPT's
intermediate iterates can be infeasible); if none is, the least-violating one, reported as
infeasible.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..util.tracker import BestTracker
from .bfgs import PRESETS, bfgs_wolfe

#: lower bound IPOPT is given for every scaled margin: its constraint tolerance (1e-4 by
#: default) then cannot leave a margin below 0 at a point it calls converged
LBG = 1e-3
#: scaled margin the restoration start aims at (5 % of the half-width inside the bounds)
RESTORE_SHIFT = 0.05
#: line searches the restoration start may take
RESTORE_MAX = 50


class Evaluations:
    """The objective's constraint passes, cached for the last point (module docstring).
    ``n_value`` / ``n_deriv`` count the forward and the derivative passes made."""

    def __init__(self, objective):
        self.obj = objective
        self.n_value = self.n_deriv = 0
        self._vkey = self._dkey = None
        self._val = self._der = None

    def values(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """J and g (nc*H,) at x."""
        key = np.asarray(x, float).tobytes()
        if key == self._dkey:
            return self._der[0], self._der[2]
        if key != self._vkey:
            cv = self.obj.constraint_values(x)
            self.n_value += 1
            self._vkey, self._val = key, (cv["J"], cv["g"])
        return self._val

    def derivs(self, x: np.ndarray):
        """J, dJ (n,), g (m,), dg (m, n) at x."""
        key = np.asarray(x, float).tobytes()
        if key != self._dkey:
            self._der = self.obj.constraint_derivs(x)
            self.n_deriv += 1
            self._dkey = key
        return self._der


class _NLPJacobian(ca.Callback):
    """(x, f, g) -> (df/dx (1, n), dg/dx (m, n)) from Evaluations.derivs."""

    def __init__(self, ev: Evaluations, n: int, m: int):
        ca.Callback.__init__(self)
        self.ev, self.n, self.m = ev, n, m
        self.construct("policy_nlp_jac", {})

    def get_n_in(self):
        return 3

    def get_n_out(self):
        return 2

    def get_sparsity_in(self, i):
        return [ca.Sparsity.dense(self.n), ca.Sparsity.dense(1), ca.Sparsity.dense(self.m)][i]

    def get_sparsity_out(self, i):
        return [ca.Sparsity.dense(1, self.n), ca.Sparsity.dense(self.m, self.n)][i]

    def eval(self, arg):
        J, dJ, g, jac = self.ev.derivs(np.array(arg[0]).ravel())
        return [dJ[None, :], jac]


class _NLP(ca.Callback):
    """x -> (f = J, g) from Evaluations.values; its Jacobian is _NLPJacobian."""

    def __init__(self, ev: Evaluations, n: int, m: int):
        ca.Callback.__init__(self)
        self.ev, self.n, self.m = ev, n, m
        self._jacobians = []  # CasADi holds no Python reference: keep them alive here
        self.construct("policy_nlp", {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 2

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.n)

    def get_sparsity_out(self, i):
        return [ca.Sparsity.dense(1), ca.Sparsity.dense(self.m)][i]

    def eval(self, arg):
        J, g = self.ev.values(np.array(arg[0]).ravel())
        return [J, g]  # a NaN here makes IPOPT shorten its step (show_eval_warnings off)

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobians.append(_NLPJacobian(self.ev, self.n, self.m))
        return self._jacobians[-1]


class _Iterates(ca.Callback):
    """IPOPT iteration callback: hands every iterate (x, f, g) to ``record``."""

    def __init__(self, n: int, m: int, record: Callable):
        ca.Callback.__init__(self)
        self.n, self.m, self.record = n, m, record
        self.construct("ipopt_constrained_iterates", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        size = {"x": self.n, "lam_x": self.n, "f": 1, "g": self.m, "lam_g": self.m}
        name = ca.nlpsol_out(i)
        return ca.Sparsity.dense(size[name]) if name in size else ca.Sparsity(0, 0)

    def eval(self, arg):
        self.record(np.array(arg[0]).ravel(), float(arg[1]), np.array(arg[2]).ravel())
        return [0]


@dataclass
class FeasibleBest:
    """The best iterate of a constrained search (module docstring)."""

    x: np.ndarray | None = None
    J: float = math.inf
    g_min: float = -math.inf  # smallest scaled margin at x
    history: list = field(default_factory=list)  # J of every iterate recorded

    def record(self, x, J: float, g: np.ndarray) -> None:
        J = float(J)
        gmin = float(np.min(g)) if np.all(np.isfinite(g)) else -math.inf
        self.history.append(J if math.isfinite(J) else math.inf)
        if not math.isfinite(J):
            return
        feasible, was = gmin >= 0, self.g_min >= 0
        if feasible and was:
            better = J < self.J
        elif feasible or was:
            better = feasible  # a feasible point beats every infeasible one
        else:
            better = gmin > self.g_min  # the least violation
        if self.x is None or better:
            self.x, self.J, self.g_min = np.array(x, float, copy=True), J, gmin

    @property
    def feasible(self) -> bool:
        return self.g_min >= 0


@dataclass
class ConstrainedResult:
    """Outcome of ipopt_constrained (optimizer.OptimResult takes its fields)."""

    best: FeasibleBest
    status: str
    success: bool
    n_iter: int
    n_value: int  # forward passes (f and g together)
    n_deriv: int  # derivative passes (grad f and dg/dtheta together)
    restored: bool  # whether the start was infeasible and restoration ran
    n_restore: int  # evaluations the restoration made


def restore_feasibility(objective, theta0: np.ndarray, g0_min: float, callback=None):
    """(start, restored, evaluations): theta0 if its margins are all >= 0, else the result of
    the restoration descent (module docstring)."""
    if g0_min >= 0:
        return theta0, False, 0
    tr = BestTracker(lambda x: objective.violation_value_and_grad(x, RESTORE_SHIFT),
                     callback, warn=True)
    bfgs_wolfe(tr, theta0, RESTORE_MAX, PRESETS["bfgs-wp"], stop=lambda it, f: f <= 0.0)
    start = theta0 if tr.best_x is None else tr.best_x
    return start, True, len(tr.history)


def ipopt_constrained(objective, theta0: np.ndarray, max_iter: int, extra: dict | None = None,
                      callback: Callable | None = None) -> ConstrainedResult:
    """IPOPT on the constrained NLP from theta0 (module docstring); ``max_iter`` IPOPT
    iterations; ``extra`` IPOPT/nlpsol options; ``callback(n_eval, J, best_J)`` per
    iterate."""
    n, m = objective.n_params, objective.n_constraint_rows
    ev = Evaluations(objective)
    best = FeasibleBest()
    J0, g0 = ev.values(theta0)
    best.record(theta0, J0, g0)
    start, restored, n_restore = restore_feasibility(objective, theta0, float(np.min(g0)))
    if restored:
        best.record(start, *ev.values(start))

    def record(x, J, g):
        best.record(x, J, g)
        if callback is not None:
            callback(len(best.history), J, best.J)

    nlp = _NLP(ev, n, m)
    it_cb = _Iterates(n, m, record)
    x = ca.MX.sym("theta", n)
    f, g = nlp(x)
    opts = {"ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": max_iter,
            "ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-6,
            "ipopt.acceptable_tol": 1e-4, "ipopt.watchdog_shortened_iter_trigger": 0,
            "ipopt.sb": "yes", "iteration_callback": it_cb, "show_eval_warnings": False}
    opts.update(extra or {})
    solver = ca.nlpsol("policy_ipopt_constrained", "ipopt", {"x": x, "f": f, "g": g}, opts)
    sol = solver(x0=start, lbg=LBG, ubg=ca.inf)
    stats = solver.stats()
    xs = np.array(sol["x"]).ravel()
    best.record(xs, *ev.values(xs))  # the end point, as the iterates
    return ConstrainedResult(best, str(stats.get("return_status")), bool(stats.get("success")),
                             int(stats.get("iter_count", 0)), ev.n_value, ev.n_deriv,
                             restored, n_restore)
