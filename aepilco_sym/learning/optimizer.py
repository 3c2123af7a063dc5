"""Policy optimisation on the objective graph, by name:

- ``"lbfgsb"``: scipy's L-BFGS-B (``"bfgs"`` in run folders written before the others);
- ``"bfgs-wp"``: full BFGS with a Wolfe-Powell line search (bfgs.py, preset "bfgs-wp": the
  Nocedal-Wright zoom, slope-ratio first step, steepest descent after a failure), the default;
- ``"bfgs-wp-orig"``: the original package's own BFGS search (bfgs.py, preset "bfgs-wp-orig");
- ``"ipopt"``: IPOPT with a limited-memory Hessian; on an objective with chance constraints
  (objective/constraints.py) the constrained NLP of learning/constrained.py.

With constraints, the BFGS searches and L-BFGS-B minimise J + rho P (the objective's penalty
weight rho, Objective.with_penalty), and the result says whether the point found keeps every
predicted bound (``feasible``, ``min_margin``).

All return the best parameters seen (copied at evaluation time, so later iterates cannot
overwrite them), the history of J, and the solver's own status; a failure is reported in
``status``/``success``, never swallowed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from ..util.tracker import BestTracker
from ..util.validate import integer
from .bfgs import PRESETS, bfgs_wolfe
from .constrained import ipopt_constrained
from .stall import Stall

METHODS = ("lbfgsb", "bfgs-wp", "bfgs-wp-orig", "ipopt")


@dataclass
class OptimResult:
    """Outcome of one policy optimisation."""

    theta: np.ndarray  # best parameters seen (n_params,)
    J: float  # objective at theta
    history: list[float] = field(default_factory=list)  # J per evaluation (IPOPT: per iterate);
    # inf where J or its gradient was not finite
    status: str = ""  # solver's status text
    success: bool = False
    n_iter: int = 0
    n_eval: int = 0
    J0: float = float("nan")
    n_failed: int = 0  # evaluations with a non-finite J or gradient (told to the solver as large)
    #: with constraints (None without): whether every scaled margin at theta is >= 0, the
    #: smallest one, and whether IPOPT's start (the penalty search's point) was infeasible
    feasible: bool | None = None
    min_margin: float | None = None
    restored: bool | None = None


def optimize_policy(objective, theta0, *, method: str = "bfgs-wp", max_iter: int = 150,
                    stall: tuple[int, float] | None = None,
                    callback: Callable | None = None, ipopt_options: dict | None = None,
                    feasible_polish: bool = True) -> OptimResult:
    """Minimise ``objective`` (an objective.Objective or codegen.CompiledObjective) from theta0.

    ``max_iter`` is the budget in line searches (the reference package's unit: 150).
    method 'lbfgsb': scipy L-BFGS-B, one iteration per line search, at most 3 max_iter + 20
    evaluations. 'bfgs-wp', 'bfgs-wp-orig': bfgs.bfgs_wolfe with that preset, at most 30
    evaluations per line search.
    'ipopt': IPOPT with a limited-memory Hessian on the same graph, ``max_iter`` iterations;
    with constraints the penalty search first (``max_iter`` line searches), then IPOPT on the
    constrained NLP from its point (learning/constrained.py), which when outside the bounds
    is first polished inside (``feasible_polish``).
    ``stall = (window, rel_tol)`` (the BFGS searches only) ends the search earlier, once ``window``
    line searches lowered J by less than ``rel_tol`` relative (``Stall``); ``max_iter`` is
    then the cap. ``callback(n_eval, J, best_J)``.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if stall is not None and method not in PRESETS:
        raise ValueError(f"the stall rule is a setting of the BFGS searches "
                         f"({', '.join(PRESETS)}), not of {method!r}")
    integer(max_iter, "max_iter")
    theta0 = np.asarray(theta0, float).copy()
    tr = BestTracker(objective.value_and_grad, callback, warn=True)
    J0, _ = tr(theta0)
    if tr.best_x is None:
        raise ValueError("the objective or its gradient is not finite at the initial "
                         f"parameters (J = {tr.history[0]})")
    constrained = getattr(objective, "constraints", None) is not None
    if method == "ipopt" and constrained:
        r = ipopt_constrained(objective, theta0, int(max_iter), ipopt_options, callback,
                              feasible_polish)
        res = OptimResult(theta=r.best.x, J=r.best.J, history=r.best.history,
                          status=r.status, success=r.success, n_iter=r.n_iter,
                          n_eval=r.n_value + r.n_deriv + r.n_restore, J0=r.J0,
                          n_failed=tr.n_failed + r.n_failed, restored=r.restored)
    else:
        if method == "lbfgsb":
            out = minimize(tr, theta0, jac=True, method="L-BFGS-B",
                           options={"maxiter": int(max_iter), "maxfun": 3 * int(max_iter) + 20})
            status, success, nit = str(out.message), bool(out.success), int(out.nit)
        elif method in PRESETS:
            rule = None if stall is None else Stall(*stall)
            _, _, nit, status = bfgs_wolfe(tr, theta0, int(max_iter), PRESETS[method],
                                           stop=rule)
            success = status in ("iteration limit", "stalled")
        else:
            status, success, nit = _ipopt(objective, theta0, tr, int(max_iter), ipopt_options)
        res = OptimResult(theta=tr.best_x, J=tr.best_value, history=tr.history,
                          status=status, success=success, n_iter=nit,
                          n_eval=len(tr.history), J0=J0, n_failed=tr.n_failed)
    if constrained:  # every step's margin at the point returned
        res.min_margin = float(np.min(objective.constraint_values(res.theta)["g"]))
        res.feasible = res.min_margin >= 0
    return res


class _IpoptIterates(ca.Callback):
    """IPOPT iteration callback: hands every accepted iterate (x, f) to the tracker."""

    def __init__(self, n: int, record: Callable):
        ca.Callback.__init__(self)
        self.n, self.record = n, record
        self.construct("ipopt_iterates", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.n)
        if name == "f":
            return ca.Sparsity.dense(1)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        self.record(np.array(arg[0]).ravel(), float(arg[1]))
        return [0]


def _ipopt(objective, theta0, tr: BestTracker, max_iter: int, extra: dict | None):
    """IPOPT through casadi.nlpsol on the symbolic J(theta; data).

    Setup: limited-memory Hessian, no watchdog (its trial steps jumped into the flat,
    saturated-cost region and stopped there as 'optimal'), every iterate recorded so the best
    one is returned.
    """
    fns = objective.functions
    theta = ca.MX.sym("theta", objective.n_params)
    starts = objective.start_data()  # one input list, or one per start component
    J = fns.breakdown(theta, *starts[0])[0]  # first derivatives only
    if len(starts) > 1:
        J = (J + sum(fns.breakdown(theta, *d)[0] for d in starts[1:])) / len(starts)

    cb = _IpoptIterates(objective.n_params, tr.record)
    opts = {"ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": max_iter,
            "ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-6,
            "ipopt.acceptable_tol": 1e-4, "ipopt.watchdog_shortened_iter_trigger": 0,
            "ipopt.sb": "yes",
            "iteration_callback": cb}
    opts.update(extra or {})
    solver = ca.nlpsol("policy_ipopt", "ipopt", {"x": theta, "f": J}, opts)
    sol = solver(x0=theta0)
    stats = solver.stats()
    tr(np.array(sol["x"]).ravel())  # the end point through the same path as BFGS
    return str(stats.get("return_status")), bool(stats.get("success")), int(
        stats.get("iter_count", 0))
