"""``make_objective``: the AEPILCO objective of a problem as a ready-to-optimise object.

The numeric side of graph.py: data converted to DM once, ``value_and_grad`` / ``breakdown``
at a theta, and the choice of backend for the N-sized work (``resolve_backend``). With
chance constraints (objective/constraints.py) it also evaluates their margins together with J
(``constraint_values``, ``constraint_derivs``) and, for the BFGS searches, J + rho P.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ..gp.model import GaussianProcess, fit_gp, gp_from_hyp
from ..native.build import compiler
from ..policy.rbf import RBFPolicy
from ..problems.base import Problem
from ..problems.constraints import ConstraintSet
from ..util.validate import as_array, finite_scalar, integer
from .constraints import CONSTRAINT_FORMS, TAU, risk_z
from .graph import ObjectiveFunctions, build_objective
from .start_mixture import check_share, mixture_moments, start_components
from .tail_mass import cdf_margins, huber, soft_min
from .terms import EXPLORATION_MODES

#: Where the N-sized work of moment matching runs: 'compiled' (the fused C block), 'graph'
#: (the pure MX graph, the reference) or 'auto' (compiled if a C compiler is on PATH).
RUNTIME_BACKENDS = ("auto", "compiled", "graph")


def resolve_backend(backend: str) -> str:
    """'auto' -> 'compiled' if a C compiler is on PATH, else 'graph'; others unchanged."""
    if backend not in RUNTIME_BACKENDS:
        raise ValueError(f"backend must be one of {RUNTIME_BACKENDS}, got {backend!r}")
    if backend == "auto":
        return "graph" if compiler() is None else "compiled"
    return backend


@dataclass
class Objective:
    """J(theta) and dJ/dtheta for one problem, GP and policy (paper Eq. 12).

    Data enter the compiled Functions as inputs (converted to DM once here), so a new trial
    with the same shapes reuses the graph.
    """

    problem: Problem
    gp: GaussianProcess
    policy: object  # RBFPolicy or LinearPolicy (policy/)
    alpha: float
    functions: ObjectiveFunctions
    theta0: np.ndarray
    m0: np.ndarray
    S0: np.ndarray
    literal_sign: bool = False
    exploration: str = "paper"  # terms.EXPLORATION_MODES
    #: subtracted from every J: the 'normalised' term's value at its reference policy
    #: (with_reference), so that term is 0 there; 0 for the other modes
    J_offset: float = 0.0
    #: chance constraints on the predicted states (None: unconstrained), their per-step risk
    #: and the weight rho of their penalty in value_and_grad (0: J alone, as IPOPT sees it)
    constraints: ConstraintSet | None = None
    risk: float = 0.05
    penalty: float = 0.0
    #: the rows IPOPT sees (objective/constraints.py: 'step' or 'smooth')
    constraint_form: str = "step"
    #: the policy predicted on noisy observations (objective/propagate.py, step 2)
    noisy_input: bool = False
    #: J averaged over 2 D0 + 1 Gaussians that together are N(m0, S0) (objective/
    #: start_mixture.py); the share lam of S0 moved into their spread, 0: the one Gaussian
    start_mixture: float = 0.0
    _data: list = field(default_factory=list, repr=False)
    _con: list = field(default_factory=list, repr=False)
    _starts: list = field(default_factory=list, repr=False)  # _data per start component

    def __post_init__(self):
        p = self.problem
        self._data = [ca.DM(self.m0), ca.DM(self.S0), ca.DM(self.gp.X), ca.DM(self.gp.beta),
                      ca.DM(self.gp.iK_stacked()), ca.DM(self.gp.hyp),
                      ca.DM(np.asarray(p.cost_C, float)), ca.DM(np.asarray(p.cost_target)),
                      ca.DM(self.alpha)]
        if self.constraints is not None:
            c = self.constraints
            self._con = [ca.DM(c.A), ca.DM(c.lo), ca.DM(c.hi), ca.DM(risk_z(self.risk))]
        self._starts = [self._data]
        if check_share(self.start_mixture) > 0:
            means, covs = start_components(self.m0, self.S0, self.start_mixture)
            self._starts = [[ca.DM(m), ca.DM(S), *self._data[2:]]
                            for m, S in zip(means, covs, strict=True)]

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
        """J (float) and dJ/dtheta (n_params,) at theta (n_params,); with constraints and a
        penalty weight rho > 0, J + rho P and its gradient (the BFGS searches' objective)."""
        if self.penalised:
            return self.merit(theta, self.penalty)[:2]
        return mean_value_grad(self.functions.value_grad, self._theta(theta), self._starts,
                               self.J_offset)

    def value(self, theta) -> float:
        if self.penalised:
            return self.value_and_grad(theta)[0]
        th = self._theta(theta)
        J = sum(float(self.functions.breakdown(th, *d)[0]) for d in self._starts)
        return J / len(self._starts) - self.J_offset

    def start_data(self) -> list:
        """The DM inputs after theta of each start component (one list: no mixture), whose
        J and gradient value_and_grad averages."""
        return [list(d) for d in self._starts]

    # ---- chance constraints (objective/constraints.py) -------------------------------------
    @property
    def penalised(self) -> bool:
        """Whether value_and_grad carries the constraints' penalty."""
        return self.constraints is not None and self.penalty > 0

    @property
    def n_constraint_rows(self) -> int:
        """The rows IPOPT sees: ncon * H ('step'), ncon ('smooth'), times the K start
        components of a mixture; ncon ('cdf', any K); 0 without constraints."""
        if self.constraints is None:
            return 0
        if self.constraint_form == "cdf":  # the mixture's own probability: one row each
            return self.constraints.n
        per = self.constraints.n * (self.H if self.constraint_form == "step" else 1)
        return per * len(self._starts)

    def _cons(self):
        if self.constraints is None:
            raise ValueError("this objective has no constraints (make_objective(..., "
                             "constraints=...))")
        return self.functions.constraints

    def _per_start(self, fn: ca.Function, theta, *extra) -> list:
        """fn's outputs as numpy arrays, one list per start component (one: no mixture)."""
        th = self._theta(theta)
        return [[np.array(v) for v in fn(th, *d, *self._con, *extra)] for d in self._starts]

    def merit(self, theta, rho: float, shift: float = 0.0) -> tuple[float, np.ndarray, float]:
        """F = J + rho P_shift, dF/dtheta (n_params,) and P_shift = sum h(max(0, shift - g))
        at theta: the BFGS searches' objective (shift 0) and the restoration start's (IPOPT).
        With a start mixture, the components' mean of each (so P is the mean violation)."""
        if self.constraint_form == "cdf":  # P on the probability margins q_t, every step
            cv = self.constraint_values(theta)
            P, dh = huber(np.maximum(0.0, shift - cv["margin"]))
            dJ, dS = self._seeded(theta, cv, -rho * dh)  # d(rho P)/dq = -rho h'
            return cv["J"] + rho * P, dJ + dS.sum(axis=0), P
        outs = self._per_start(self._cons().penalised, theta, rho, shift)
        F, dF, P = (sum(o[i] for o in outs) / len(outs) for i in range(3))
        return F.item() - self.J_offset, dF.ravel(), P.item()

    def _seeded(self, theta, cv: dict, c) -> tuple[np.ndarray, np.ndarray]:
        """dJ/dtheta (n_params,) (the components' mean) and d(sum_t c_jt q_jt)/dtheta
        (ncon, n_params) for seeds c (ncon, H) on q (tail_mass.py)."""
        th = self._theta(theta)
        dJ, dS = 0.0, 0.0
        for d, smu, ssd in zip(self._starts, c * cv["q_mu"], c * cv["q_sd"], strict=True):
            jac = np.array(self._cons().seeded(th, *d, *self._con, ca.DM(smu), ca.DM(ssd))[3])
            dJ, dS = dJ + jac[0], dS + jac[1:]
        return dJ / len(self._starts), dS

    def constraint_values(self, theta) -> dict:
        """One forward pass: J (without penalty), the scaled margins g (ncon*H,) (row
        j*H + t-1: constraint j at step t, in units of its half-width), margin, mu, sd
        (ncon, H) in the constrained quantity's units, P = sum h(max(0, -g)) (h: Huber), and
        ``rows``, what IPOPT sees (g, or for 'smooth' the soft minima (ncon,)).

        With a start mixture of K components (start_mixture.py) every component keeps its
        own bounds: g and rows are the components' stacked (component k's block first at
        k * ncon*H, resp. k * ncon), and since each component then leaves a bound with at
        most its risk, so does the equal-weight mixture. margin is the worst component's;
        mu +- z sd is the smallest interval holding every component's band mu_k +- z sd_k
        (its exact margin is the worst component's); J and P are the components' means.

        The 'cdf' form (tail_mass.py): g (ncon*H,) and margin (ncon, H) are instead
        q = 1 - P_t / eps, P_t the (mixture's) predicted probability outside, rows its soft
        minima (ncon,), P the penalty on q, and q_mu, q_sd (K, ncon, H) q's partials."""
        outs = self._per_start(self._cons().values, theta)
        J, g, margin, mu, sd, P, soft = outs[0]
        if len(outs) > 1:
            z = float(self._con[3])
            J, P = (sum(o[i] for o in outs) / len(outs) for i in (0, 5))
            g, soft = (np.concatenate([o[i].ravel() for o in outs]) for i in (1, 6))
            margin = np.min([o[2] for o in outs], axis=0)
            lo = np.min([o[3] - z * o[4] for o in outs], axis=0)
            hi = np.max([o[3] + z * o[4] for o in outs], axis=0)
            mu, sd = (lo + hi) / 2, (hi - lo) / (2 * z)
        g = np.asarray(g).ravel()
        out = {"J": J.item() - self.J_offset, "g": g, "margin": margin, "mu": mu, "sd": sd,
               "P": P.item(),
               "rows": g if self.constraint_form == "step" else np.asarray(soft).ravel()}
        if self.constraint_form == "cdf":  # the mixture's probability outside (tail_mass.py)
            c = self.constraints
            q, q_mu, q_sd = cdf_margins([o[3] for o in outs], [o[4] for o in outs], c.lo,
                                        c.hi, self.risk)
            out |= {"g": q.ravel(), "margin": q, "rows": soft_min(q, TAU)[0], "q_mu": q_mu,
                    "q_sd": q_sd, "P": huber(np.maximum(0.0, -q))[0]}
        return out

    def constraint_derivs(self, theta):
        """J, dJ/dtheta (n_params,), the rows r IPOPT sees and dr/dtheta (rows, n_params):
        IPOPT's first derivatives from one evaluation of the graph per start component
        (a mixture: J and dJ the components' means, r and dr stacked as in
        constraint_values)."""
        if self.constraint_form == "cdf":  # r_j = softmin_t q_jt: seeds its weights
            cv = self.constraint_values(theta)
            r, w = soft_min(cv["margin"], TAU)
            dJ, dr = self._seeded(theta, cv, w)
            return cv["J"], dJ, r, dr
        outs = self._per_start(self._cons().derivs(self.constraint_form), theta)
        J, dJ = (sum(o[i] for o in outs) / len(outs) for i in (0, 1))
        r = np.concatenate([o[2].ravel() for o in outs])
        jac = np.vstack([o[3] for o in outs])
        return J.item() - self.J_offset, dJ.ravel(), r, jac

    def with_penalty(self, rho: float) -> Objective:
        """The same objective with penalty weight ``rho`` >= 0 in value_and_grad."""
        rho = finite_scalar(rho, "penalty weight")
        if rho < 0:
            raise ValueError(f"penalty weight must be >= 0, got {rho}")
        return replace(self, penalty=rho)

    def breakdown(self, theta) -> dict:
        """J, its two parts (cost = sum_t E[c_t], explore = J - cost) and per step E[c_t],
        Var[c_t], ln|Sigma_t|, the information gain I_t (H,), M_t (H, D0), Sigma_t (H, D0, D0);
        with constraints also margin, con_mu, con_sd (ncon, H) and the penalty P (unweighted;
        J here never includes it)."""
        D0, H = self.problem.n_state, self.H
        th = self._theta(theta)
        parts = []
        for d in self._starts:
            J, Ec, Vc, LD, M, Sig, info = self.functions.breakdown(th, *d)
            parts.append((float(J), np.array(Ec).ravel(), np.array(Vc).ravel(),
                          np.array(LD).ravel(), np.array(info).ravel(), np.array(M).T,
                          np.array(Sig).reshape(D0, H, D0).transpose(1, 0, 2)))
        J, Ec, Vc, LD, info, M, Sig = (np.array(v) for v in zip(*parts, strict=True))
        # mixture: J and its terms are the components' means; the cost's and the state's
        # predicted moments those of the equal-weight mixture
        Ec_m, Vc_m = mixture_moments(Ec[..., None], Vc[..., None, None])
        M_m, Sig_m = mixture_moments(M, Sig)
        J, Ec_m = float(J.mean()) - self.J_offset, Ec_m[:, 0]
        out = {"J": J, "cost": float(Ec_m.sum()), "explore": J - float(Ec_m.sum()),
               "Ec": Ec_m, "Vc": Vc_m[:, 0, 0], "logdet": LD.mean(axis=0),
               "info": info.mean(axis=0), "M": M_m, "Sigma": Sig_m}
        if self.constraints is not None:  # and, per constraint and step, the margins
            cv = self.constraint_values(theta)
            out |= {"margin": cv["margin"], "con_mu": cv["mu"], "con_sd": cv["sd"],
                    "penalty": cv["P"]}
        return out

    def with_alpha(self, alpha: float) -> Objective:
        """The same objective with exploration weight ``alpha`` (graphs and data shared). The
        term is linear in alpha, so a reference offset (with_reference) is scaled with it; set
        a reference after the weight when the old weight was 0."""
        alpha = finite_scalar(alpha, "alpha")
        offset = self.J_offset * alpha / self.alpha if self.alpha != 0 else 0.0
        return replace(self, alpha=alpha, J_offset=offset)

    def with_reference(self, theta) -> Objective:
        """'normalised' mode: the same objective with its exploration term measured from its
        value at ``theta`` (the search's start policy), so J(theta) = sum_t E[c_t] there.
        Other modes are returned unchanged (their terms are the paper's or absolute)."""
        if self.exploration != "normalised":
            return self
        zero = replace(self, J_offset=0.0)
        return replace(self, J_offset=zero.breakdown(theta)["explore"])

    def rbf_params(self, centres, targets, log_lengthscales) -> np.ndarray:
        """Pack centres (nc, P), targets (nc, U), log length-scales (P,) or (P, U) into theta."""
        if not isinstance(self.policy, RBFPolicy):
            raise ValueError(f"rbf_params needs an RBF policy, this objective has "
                             f"{type(self.policy).__name__}")
        return self.policy.pack(centres, targets, log_lengthscales)

    def data_args(self) -> list:
        """The DM inputs after theta, in objective.INPUT_NAMES order."""
        return list(self._data)


def mean_value_grad(value_grad: ca.Function, theta: ca.DM, starts: list,
                    offset: float = 0.0) -> tuple[float, np.ndarray]:
    """J - offset and dJ/dtheta (n_params,) averaged over the start components' inputs
    ``starts`` (a list of input lists after theta), summed in their order."""
    J, g = value_grad(theta, *starts[0])
    J, g = float(J), np.array(g).ravel()
    for d in starts[1:]:
        Jk, gk = value_grad(theta, *d)
        J, g = J + float(Jk), g + np.array(gk).ravel()
    if len(starts) > 1:
        J, g = J / len(starts), g / len(starts)
    return J - offset, g


def make_objective(problem: Problem, X, Y, *, alpha: float = 0.0, seed: int = 0, log_hyp=None,
                   n_centres: int | None = None, H: int | None = None,
                   literal_sign: bool = False, backend: str = "auto",
                   horizon_mode: str = "inline", gp: GaussianProcess | None = None,
                   policy=None, exploration: str = "paper", constraints=None,
                   risk: float = 0.05, penalty: float = 0.0,
                   constraint_form: str = "step", noisy_input: bool = False,
                   start_mixture: float = 0.0) -> Objective:
    """The objective of ``problem`` on dynamics data X (n, D), Y (n, E).

    X rows are GP inputs in the problem's layout (cart pole: [x, xd, thd, sin th, cos th, u]),
    Y rows the state differences (cart pole: [x, xd, thd, th]). ``log_hyp`` (D+2, E) fixes the
    GP hyperparameters (no training). alpha weights the exploration term (> 0 rewards entropy;
    ``literal_sign`` uses Eq. 12's printed sign instead). ``gp`` passes a fitted GP directly.
    ``policy`` (policy/) defaults to the problem's RBF policy with ``n_centres`` centres; the
    start theta is ``policy.initial_params(problem, default_rng(seed))``. ``exploration`` is
    the term alpha weights (objective.terms: 'paper', 'normalised', 'info-gain').
    ``constraints``: chance constraints on the predicted states, a problems.ConstraintSet or
    declarations (state, lo, hi) (problems/constraints.py), each kept with probability
    >= 1 - ``risk`` per step (objective/constraints.py); ``penalty`` rho > 0 adds rho P to
    value_and_grad (the BFGS searches), 0 leaves J alone (IPOPT takes them as constraints);
    ``constraint_form`` chooses IPOPT's rows ('step' or 'smooth', objective/constraints.py).
    ``noisy_input``: predict the policy acting on noisy observations, the GP's noise
    variance / 2 per state (objective/propagate.py); off: the original package's J.
    ``start_mixture``: lam in (0, 1) averages J over 2 D0 + 1 Gaussians that together are the
    start distribution (objective/start_mixture.py); 0: J from N(m0, S0) itself.
    """
    if not isinstance(problem, Problem):
        raise ValueError(f"problem must be a Problem (e.g. aepilco_sym.problems.CARTPOLE), "
                         f"got {problem!r}")
    prob = problem
    alpha = finite_scalar(alpha, "alpha")
    D, E = prob.n_gp_in, prob.n_state
    if gp is None:
        X = as_array(X, "X", ("n", D))
        Y = as_array(Y, "Y", (X.shape[0], E))
        if log_hyp is not None:
            gp = gp_from_hyp(X, Y, as_array(log_hyp, "log_hyp", (D + 2, E)))
        else:
            gp = fit_gp(X, Y, seed=seed, n_inducing=prob.n_inducing)
    if policy is None:
        if n_centres is not None:
            integer(n_centres, "n_centres")
        policy = RBFPolicy.for_problem(prob, n_centres)
    elif n_centres is not None:
        raise ValueError("give either policy or n_centres, not both")
    H = prob.horizon if H is None else integer(H, "H")
    if exploration not in EXPLORATION_MODES:
        raise ValueError(f"exploration must be one of {EXPLORATION_MODES}, got {exploration!r}")
    if literal_sign and exploration == "info-gain":
        raise ValueError("literal_sign is a reading of the paper's term, not of 'info-gain'")
    if constraints is not None and not isinstance(constraints, ConstraintSet):
        constraints = prob.constraint_set(constraints)
    if constraints is not None and constraints.n == 0:
        constraints = None
    risk_z(risk)
    if constraint_form not in CONSTRAINT_FORMS:
        raise ValueError(f"constraint_form must be one of {CONSTRAINT_FORMS}, got "
                         f"{constraint_form!r}")
    penalty = finite_scalar(penalty, "penalty weight")
    if penalty < 0:
        raise ValueError(f"penalty weight must be >= 0, got {penalty}")
    fns = build_objective(prob, policy, gp.N, int(H), backend=resolve_backend(backend),
                          horizon_mode=horizon_mode, literal_sign=literal_sign,
                          exploration=exploration,
                          n_constraints=0 if constraints is None else constraints.n,
                          noisy_input=bool(noisy_input))
    theta0 = policy.initial_params(prob, np.random.default_rng(seed))
    return Objective(prob, gp, policy, alpha, fns, theta0, prob.m0, prob.S0, bool(literal_sign),
                     exploration, constraints=constraints, risk=float(risk), penalty=penalty,
                     constraint_form=constraint_form, noisy_input=bool(noisy_input),
                     start_mixture=check_share(start_mixture))
