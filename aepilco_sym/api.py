"""``make_objective``: the AEPILCO objective of a problem as a ready-to-optimise object."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import ckernel
from .gp import GaussianProcess, fit_gp, gp_from_hyp
from .objective import ObjectiveFunctions, build_objective
from .policy import RBFPolicy
from .problems import Problem, get_problem
from .qkernel import qkernel_graph
from .validate import as_array, as_finite_scalar

KERNELS = ("auto", "compiled", "graph")


def resolve_kernel(kernel: str):
    """'graph' -> the MX reference; 'compiled' -> C kernel; 'auto' -> compiled if a C compiler
    is on PATH, else graph."""
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
    if kernel == "graph" or (kernel == "auto" and ckernel.compiler() is None):
        return qkernel_graph
    return ckernel.qkernel_compiled


def default_log_lengthscales(problem: Problem) -> np.ndarray:
    """Initial RBF log length-scales (P,): 1 on plain states, 0.7 on sin/cos (the reference's
    cart-pole choice, generalised)."""
    n_plain = problem.n_state - len(problem.angle_idx)
    return np.log(np.r_[np.ones(n_plain), 0.7 * np.ones(2 * len(problem.angle_idx))])


def sample_centres(problem: Problem, n: int, rng: np.random.Generator) -> np.ndarray:
    """n RBF centres (n, P): samples of x0 ~ N(mu0, S0), augmented, at the policy inputs."""
    x = rng.multivariate_normal(problem.m0, problem.S0, size=n)
    return problem.augment(x)[:, list(problem.policy_idx)]


@dataclass
class Objective:
    """J(theta) and dJ/dtheta for one problem, GP and policy (paper Eq. 12).

    Data enter the compiled Functions as inputs (converted to DM once here), so a new trial
    with the same shapes reuses the graph.
    """

    problem: Problem
    gp: GaussianProcess
    policy: RBFPolicy
    alpha: float
    functions: ObjectiveFunctions
    theta0: np.ndarray
    m0: np.ndarray
    S0: np.ndarray
    literal_sign: bool = False
    _data: list = field(default_factory=list, repr=False)

    def __post_init__(self):
        p = self.problem
        self._data = [ca.DM(self.m0), ca.DM(self.S0), ca.DM(self.gp.X), ca.DM(self.gp.beta),
                      ca.DM(self.gp.iK_stacked()), ca.DM(self.gp.hyp),
                      ca.DM(np.asarray(p.cost_C, float)), ca.DM(np.asarray(p.cost_target)),
                      ca.DM(self.alpha)]

    @property
    def n_params(self) -> int:
        return self.policy.n_params

    @property
    def H(self) -> int:
        return self.functions.H

    def initial_params(self) -> np.ndarray:
        return self.theta0.copy()

    def _theta(self, theta) -> ca.DM:
        return ca.DM(as_array(theta, "theta", (self.n_params,)))

    def value_and_grad(self, theta) -> tuple[float, np.ndarray]:
        """J (float) and dJ/dtheta (n_params,) at theta (n_params,)."""
        J, g = self.functions.value_grad(self._theta(theta), *self._data)
        return float(J), np.array(g).ravel()

    def value(self, theta) -> float:
        return float(self.functions.breakdown(self._theta(theta), *self._data)[0])

    def breakdown(self, theta) -> dict:
        """J and per-step E[c_t], Var[c_t], ln|Sigma_t| (H,), M_t (H, D0), Sigma_t (H, D0, D0)."""
        J, Ec, Vc, LD, M, Sig = self.functions.breakdown(self._theta(theta), *self._data)
        D0, H = self.problem.n_state, self.H
        Sig = np.array(Sig).reshape(D0, H, D0).transpose(1, 0, 2)  # blocks side by side
        return {"J": float(J), "Ec": np.array(Ec).ravel(), "Vc": np.array(Vc).ravel(),
                "logdet": np.array(LD).ravel(), "M": np.array(M).T, "Sigma": Sig}

    def rbf_params(self, centres, targets, log_lengthscales) -> np.ndarray:
        """Pack centres (nc, P), targets (nc, U), log length-scales (P,) or (P, U) into theta."""
        return self.policy.pack(centres, targets, log_lengthscales)

    def data_args(self) -> list:
        """The DM inputs after theta, in objective.INPUT_NAMES order."""
        return list(self._data)


def make_objective(problem, X, Y, *, alpha: float = 0.0, seed: int = 0, log_hyp=None,
                   n_centres: int | None = None, H: int | None = None,
                   literal_sign: bool = False, kernel: str = "auto",
                   horizon_mode: str = "inline", gp: GaussianProcess | None = None) -> Objective:
    """The objective of ``problem`` (name or Problem) on dynamics data X (n, D), Y (n, E).

    X rows are GP inputs in the problem's layout (cart pole: [x, xd, thd, sin th, cos th, u]),
    Y rows the state differences (cart pole: [x, xd, thd, th]). ``log_hyp`` (D+2, E) fixes the
    GP hyperparameters (no training). alpha weights the exploration term (> 0 rewards entropy;
    ``literal_sign`` uses Eq. 12's printed sign instead). ``gp`` passes a fitted GP directly.
    """
    prob = get_problem(problem) if isinstance(problem, str) else problem
    if not isinstance(prob, Problem):
        raise ValueError(f"problem must be a name or a Problem, got {problem!r}")
    alpha = as_finite_scalar(alpha, "alpha")
    D, E = prob.n_gp_in, prob.n_state
    if gp is None:
        X = as_array(X, "X", (None, D))
        Y = as_array(Y, "Y", (X.shape[0], E))
        if log_hyp is not None:
            gp = gp_from_hyp(X, Y, as_array(log_hyp, "log_hyp", (D + 2, E)))
        else:
            gp = fit_gp(X, Y, seed=seed, n_inducing=prob.n_inducing)
    nc = prob.n_centres if n_centres is None else n_centres
    if isinstance(nc, bool) or not isinstance(nc, (int, np.integer)) or nc < 1:
        raise ValueError(f"n_centres must be a positive integer, got {n_centres!r}")
    H = prob.horizon if H is None else H
    if isinstance(H, bool) or not isinstance(H, (int, np.integer)) or H < 1:
        raise ValueError(f"H must be a positive integer, got {H!r}")
    policy = RBFPolicy(prob.n_policy_in, prob.n_actions, int(nc), tuple(prob.u_max))
    fns = build_objective(prob, policy, gp.N, int(H), kernel=resolve_kernel(kernel),
                          horizon_mode=horizon_mode, literal_sign=literal_sign)
    rng = np.random.default_rng(seed)
    theta0 = policy.initial_params(rng, sample_centres(prob, int(nc), rng),
                                   default_log_lengthscales(prob))
    return Objective(prob, gp, policy, alpha, fns, theta0, prob.m0, prob.S0, bool(literal_sign))
