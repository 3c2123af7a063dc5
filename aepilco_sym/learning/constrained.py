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

Start: the penalty search's point. From the previous policy (warm start) the penalty search
runs first, BFGS (bfgs-wp) on J + rho P with the search's budget (rho: the objective's
penalty weight, or RESTORE_RHO); it ends at a low J a few millimetres inside or outside the
bounds, and IPOPT then enforces them exactly from there. When that point is outside
(``restored``), the polish (``feasible_polish``, on by default) first carries it inside: up
to POLISH_ROUNDS more penalty searches from it, each with 10x the last rho and aiming
POLISH_SHIFT half-widths inside the bounds, until its margins all reach IPOPT's bound LBG.
Without it IPOPT's own restoration took points 2-8 % of a half-width outside, at J 28-31 of
40, to policies that keep the pole hanging (J 40, where the saturating cost is flat and
IPOPT never left), in three replayed trials of the cart-pole benchmark at |x| <= 0.35 m; the
polished points were inside at J 27-32 (bench/results/constraints-0.35-polish/). IPOPT alone
was measured to do worse on both counts (README, "Safe policy search"): from a feasible warm
start it left the feasible region at once and ended, feasible again, at a higher J than the
penalty search's; and the two restorations tried first (descent on the violation alone, or
on the merit ended at its first point inside the bounds) led in the first trials to policies
that keep the pole hanging, where the saturating cost is flat and IPOPT never left. IPOPT's
filter is kept near the feasible region (theta_max_fact THETA_MAX_FACT: trial points
violating the bounds by more than that, in half-widths summed over rows, are rejected).

IPOPT runs at most ``max_iter`` iterations inside a box of +-TRUST around its start, and
stops earlier (User_Requested_Stop) once the lowest J of its own feasible iterates has
improved by less than STALL_TOL (relative) over STALL_WINDOW iterations (``Stall``).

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
from .stall import Stall as ProgressRule

#: lower bound IPOPT is given for every scaled margin: its constraint tolerance (1e-4 by
#: default) then cannot leave a margin below 0 at a point it calls converged
LBG = 1e-3
#: weight of the violation in the restoration's merit where the objective has none
#: (the BFGS searches' default rho)
RESTORE_RHO = 100.0
#: the polish of a penalty point outside the bounds: at most POLISH_ROUNDS penalty searches
#: of POLISH_SEARCHES line searches, rho x10 each, aiming POLISH_SHIFT half-widths inside
#: (a quadratic penalty's optimum sits outside by O(1/rho); the shift puts it inside)
POLISH_ROUNDS, POLISH_SEARCHES, POLISH_SHIFT = 3, 50, 1e-2
#: IPOPT's theta_max_fact: the largest constraint violation its filter accepts, relative
#: to max(1, the start's)
THETA_MAX_FACT = 0.1
#: IPOPT's progress rule: stop once the best feasible J improved by less than STALL_TOL
#: (relative) over STALL_WINDOW iterations
STALL_WINDOW, STALL_TOL = 10, 1e-4
#: IPOPT's box around its start: every parameter within +-TRUST of it (the RBF policy's
#: parameters are O(1); without the box IPOPT took steps of length 2000 into regions where
#: its restoration phase could not find the bounds again)
TRUST = 1.0
#: what IPOPT is told at a point where J or a margin is not finite: J = FAILED_F and every
#: margin -FAILED_F, which its filter line search rejects (it then shortens the step) where
#: a NaN would end the search (Invalid_Number_Detected)
FAILED_F = 1e10


class Evaluations:
    """The objective's constraint passes, cached for the last point (module docstring).
    ``n_value`` / ``n_deriv`` count the forward and the derivative passes made, ``n_failed``
    the answers that were not finite."""

    def __init__(self, objective):
        self.obj = objective
        self.n_value = self.n_deriv = self.n_failed = 0
        self._vkey = self._dkey = None
        self._val = self._der = None

    def values(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """J and g (ncon*H,) at x."""
        key = np.asarray(x, float).tobytes()
        if key == self._dkey:
            return self._der[0], self._der[2]
        if key != self._vkey:
            cv = self.obj.constraint_values(x)
            self.n_value += 1
            self._vkey, self._val = key, (cv["J"], cv["rows"])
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
        if not (np.all(np.isfinite(dJ)) and np.all(np.isfinite(jac))):
            self.ev.n_failed += 1
            dJ, jac = np.nan_to_num(dJ, posinf=0, neginf=0), np.nan_to_num(jac, posinf=0,
                                                                          neginf=0)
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
        if not (np.isfinite(J) and np.all(np.isfinite(g))):  # e.g. exp() overflow far out
            self.ev.n_failed += 1
            return [FAILED_F, np.full(self.m, -FAILED_F)]  # the filter rejects it: backtrack
        return [J, g]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobians.append(_NLPJacobian(self.ev, self.n, self.m))
        return self._jacobians[-1]


class _Iterates(ca.Callback):
    """IPOPT iteration callback: hands every iterate (x, f, g) to ``record``; a true answer
    stops IPOPT."""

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
        stop = self.record(np.array(arg[0]).ravel(), float(arg[1]), np.array(arg[2]).ravel())
        return [1 if stop else 0]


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
        if not math.isfinite(J):
            self._skip()
            return
        self.history.append(J)
        feasible, was = gmin >= 0, self.g_min >= 0
        if feasible and was:
            better = J < self.J
        elif feasible or was:
            better = feasible  # a feasible point beats every infeasible one
        else:
            better = gmin > self.g_min  # the least violation
        if self.x is None or better:
            self.x, self.J, self.g_min = np.array(x, float, copy=True), J, gmin

    def _skip(self) -> None:
        self.history.append(math.inf)

    @property
    def feasible(self) -> bool:
        return self.g_min >= 0


class Stall(ProgressRule):
    """IPOPT's progress rule (stall.Stall on IPOPT's own iterates, an infeasible or
    non-finite one counting as J = inf): true once they include a feasible one and the lowest
    feasible J among them improved by less than ``tol`` (relative) over the last ``window``
    iterates. The start points do not count: a feasible previous policy must not end IPOPT
    before it has reached the bounds itself."""

    def __init__(self, window: int = STALL_WINDOW, tol: float = STALL_TOL):
        super().__init__(window, tol)

    def __call__(self, J: float, g_min: float) -> bool:
        counted = J if g_min >= 0 and math.isfinite(J) else math.inf
        return super().__call__(len(self.best), counted)


@dataclass
class ConstrainedResult:
    """Outcome of ipopt_constrained (optimizer.OptimResult takes its fields)."""

    best: FeasibleBest
    status: str
    success: bool
    n_iter: int
    n_value: int  # forward passes (f and g together)
    n_deriv: int  # derivative passes (grad f and dg/dtheta together)
    n_failed: int  # of those, answers with a non-finite value (told to IPOPT as FAILED_F)
    restored: bool  # whether the penalty search's point was infeasible (then polished)
    n_restore: int  # evaluations the penalty search and the polish made
    J0: float  # J at theta0 (without penalty)


def _rho(objective) -> float:
    return objective.penalty if objective.penalty > 0 else RESTORE_RHO


def _penalty_search(objective, x0: np.ndarray, budget: int, rho: float,
                    shift: float = 0.0) -> tuple[np.ndarray, int]:
    """(best point, evaluations) of bfgs-wp on J + rho P_shift from x0."""
    tr = BestTracker(lambda x: objective.merit(x, rho, shift)[:2], warn=True)
    bfgs_wolfe(tr, x0, budget, PRESETS["bfgs-wp"])
    return (x0 if tr.best_x is None else tr.best_x), len(tr.history)


def penalty_start(objective, theta0: np.ndarray, budget: int) -> tuple[np.ndarray, int]:
    """(start, evaluations): the best point of the penalty search from theta0, ``budget`` line
    searches (module docstring)."""
    return _penalty_search(objective, theta0, budget, _rho(objective))


def polish(objective, x: np.ndarray, ev: Evaluations) -> tuple[np.ndarray, int]:
    """(point, evaluations): x carried inside the bounds by penalty searches with rho x10 per
    round aiming POLISH_SHIFT inside (module docstring), ending at the first point whose rows
    are all >= LBG, else after POLISH_ROUNDS with the last one."""
    rho, n = _rho(objective), 0
    for _ in range(POLISH_ROUNDS):
        if np.min(ev.values(x)[1]) >= LBG:
            break
        rho *= 10
        x, k = _penalty_search(objective, x, POLISH_SEARCHES, rho, POLISH_SHIFT)
        n += k
    return x, n


def ipopt_constrained(objective, theta0: np.ndarray, max_iter: int, extra: dict | None = None,
                      callback: Callable | None = None,
                      feasible_polish: bool = True) -> ConstrainedResult:
    """IPOPT on the constrained NLP from theta0 (module docstring); ``max_iter`` IPOPT
    iterations (and line searches of the penalty search); ``extra`` IPOPT/nlpsol options;
    ``callback(n_eval, J, best_J)`` per iterate; ``feasible_polish``: polish a start outside
    the bounds (``polish``) before IPOPT."""
    n, m = objective.n_params, objective.n_constraint_rows
    ev = Evaluations(objective)
    best = FeasibleBest()
    J0, g0 = ev.values(theta0)
    best.record(theta0, J0, g0)
    start, n_restore = penalty_start(objective, theta0, max_iter)
    Js, gs = ev.values(start)
    best.record(start, Js, gs)
    restored = bool(np.min(gs) < 0)
    if feasible_polish and np.min(gs) < LBG:
        start, n_polish = polish(objective, start, ev)
        best.record(start, *ev.values(start))
        n_restore += n_polish

    stall = Stall()

    def record(x, J, g) -> bool:
        best.record(x, J, g)
        if callback is not None:
            callback(len(best.history), J, best.J)
        return stall(J, float(np.min(g)) if np.all(np.isfinite(g)) else -math.inf)

    nlp = _NLP(ev, n, m)
    it_cb = _Iterates(n, m, record)
    x = ca.MX.sym("theta", n)
    f, g = nlp(x)
    opts = {"ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": max_iter,
            "ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-6,
            "ipopt.acceptable_tol": 1e-4, "ipopt.watchdog_shortened_iter_trigger": 0,
            "ipopt.sb": "yes", "ipopt.theta_max_fact": THETA_MAX_FACT,
            "iteration_callback": it_cb}
    opts.update(extra or {})
    solver = ca.nlpsol("policy_ipopt_constrained", "ipopt", {"x": x, "f": f, "g": g}, opts)
    sol = solver(x0=start, lbg=LBG, ubg=ca.inf, lbx=start - TRUST, ubx=start + TRUST)
    stats = solver.stats()
    xs = np.array(sol["x"]).ravel()
    best.record(xs, *ev.values(xs))  # the end point, as the iterates
    return ConstrainedResult(best, str(stats.get("return_status")), bool(stats.get("success")),
                             int(stats.get("iter_count", 0)), ev.n_value, ev.n_deriv,
                             ev.n_failed, restored, n_restore, J0)
