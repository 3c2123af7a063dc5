"""Chance constraints on the predicted states, built on the horizon's moments (graph.py).

For constraint j (problems/constraints.py: s = a_j^T y, y the augmented state) and step t,
the moment-matched prediction gives s_t ~ N(mu_jt, sd_jt^2) with

    mu_jt = a_j^T E[y_t],   sd_jt^2 = a_j^T Cov[y_t] a_j      (y_t from x_t ~ N(M_t, Sigma_t)
                                                                 by the exact sin/cos moments).

The per-step risk eps asks P(lo_j <= s_t <= hi_j) >= 1 - eps at every t; the Gaussian bounds

    lo_j <= mu_jt - z sd_jt,   mu_jt + z sd_jt <= hi_j,   z = Phi^-1(1 - eps/2)

give it: each tail then holds at most eps/2 (under the model's Gaussian; over the horizon the
union bound gives P(any step outside) <= H eps, so risk = delta / H bounds a whole rollout's
risk by delta). With c_j = (lo_j + hi_j)/2 and w_j = (hi_j - lo_j)/2 both bounds together
are the margin

    m_jt = w_j - |mu_jt - c_j| - z sd_jt  >= 0,

one per constraint and step. |d| is smoothed as sqrt(d^2 + (SMOOTH w_j)^2), which is at
least |d|, so the smoothed margin is at most SMOOTH w_j below the exact one (never above):
a smoothed margin >= 0 implies both bounds. Searches see the scaled margin g_jt = m_jt / w_j
(units of the half-width).

The rows IPOPT is given (``CONSTRAINT_FORMS``):

* ``step``: every g_jt >= 0, ncon H rows; their Jacobian costs about H/3 gradients of J;
* ``smooth``: one row per constraint, the soft minimum over the horizon
  s_j = -TAU ln sum_t exp(-g_jt / TAU) <= min_t g_jt, so s_j >= 0 still implies every step's
  bounds (conservative by at most TAU ln H half-widths, by about TAU ln k where k steps are
  near their bound); its Jacobian costs about one gradient.

The penalty of the BFGS searches (SafePILCO-style, soft) is always over every step, on the
violations v_jt = max(0, shift - g_jt) (P = P_0; shift > 0 aims inside):

    P_shift = sum_jt h(v_jt),   h(v) = v^2 (v <= 1),  2 v - 1 (v > 1)   (Huber: C^1),

quadratic for violations up to one half-width and linear beyond: a purely quadratic P made
the first trials' searches fail at once where a random policy's predicted cart left the
track by 60 half-widths (J + rho P ~ 5e6, its gradient ~ 4e8: two failed line searches, the
random policy kept, the real cart 8-10 m off the track for 7 trials of one seed).
"""

from __future__ import annotations

from functools import cache

import casadi as ca
from scipy.stats import norm

from ..blocks.trig import trig_moments

#: relative smoothing of |mu - c| in the margin (module docstring)
SMOOTH = 0.01
#: floor added to sd^2 so sqrt stays differentiable at a zero-variance state (1e-6 in sd)
VAR_FLOOR = 1e-12
#: temperature of the soft minimum of the 'smooth' form, in half-widths
TAU = 0.02
#: the rows IPOPT may be given (module docstring; 'cdf': objective/tail_mass.py)
CONSTRAINT_FORMS = ("step", "smooth", "cdf")
#: names of the constraint data, the inputs after graph.INPUT_NAMES
CON_INPUT_NAMES = ("con_A", "con_lo", "con_hi", "con_z")


def risk_z(risk: float) -> float:
    """z = Phi^-1(1 - risk/2) for a per-step risk in (0, 0.5); ValueError otherwise."""
    if isinstance(risk, bool) or not isinstance(risk, int | float) or not 0 < risk < 0.5:
        raise ValueError(f"risk must be a number in (0, 0.5) (the per-step probability of "
                         f"leaving the bounds), got {risk!r}")
    return float(norm.ppf(1.0 - risk / 2.0))


@cache
def margin_function(problem, ncon: int) -> ca.Function:
    """SX Function ``margins(m, S, A, lo, hi, z) -> (mu, sd, margin, g)`` for one predicted
    state x_t ~ N(m (D0,), S (D0, D0)) and ncon constraints A (ncon, D1), lo, hi (ncon,): mu, sd and
    the smoothed margin m_t (ncon,) of the module docstring in the constrained quantity's units,
    and g = m_t / w (ncon,) in units of the half-width."""
    D0, D1 = problem.n_state, problem.n_aug
    m, S = ca.SX.sym("m", D0), ca.SX.sym("S", D0, D0)
    A, lo, hi = ca.SX.sym("A", ncon, D1), ca.SX.sym("lo", ncon), ca.SX.sym("hi", ncon)
    z = ca.SX.sym("z")
    Mt, St, Ct = trig_moments(m, S, problem.angle_idx)
    q = S @ Ct
    my = ca.vertcat(m, Mt)
    Sy = ca.vertcat(ca.horzcat(S, q), ca.horzcat(q.T, St))
    mu = A @ my
    sd = ca.sqrt(ca.fmax(ca.sum2((A @ Sy) * A), 0) + VAR_FLOOR)  # round-off: >= 0
    c, w = (lo + hi) / 2, (hi - lo) / 2
    margin = w - ca.sqrt((mu - c) ** 2 + (SMOOTH * w) ** 2) - z * sd
    return ca.Function("constraint_margins", [m, S, A, lo, hi, z], [mu, sd, margin, margin / w],
                       ["m", "S", "A", "lo", "hi", "z"], ["mu", "sd", "margin", "g"])


def horizon_margins(problem, Ms, Ss, con):
    """Over the horizon: mu, sd, margin (ncon, H), the scaled margins g (ncon*H,), row j*H + t-1
    = g_jt, and their soft minima s (ncon,) ('smooth' form), from the predicted means Ms and
    covariances Ss (lists of H MX) and the constraint symbols con = [A, lo, hi, z]."""
    A, lo, hi, z = con
    ncon = A.shape[0]
    fn = margin_function(problem, ncon)
    cols = [fn(m, S, A, lo, hi, z) for m, S in zip(Ms, Ss, strict=True)]
    mu, sd, margin, G = (ca.horzcat(*[c[i] for c in cols]) for i in range(4))
    soft = ca.vertcat(*[-TAU * ca.logsumexp(-G[j, :].T / TAU) for j in range(ncon)])
    return mu, sd, margin, ca.vec(G.T), soft


def penalty(g, shift):
    """P_shift = sum h(max(0, shift - g)) over the scaled margins g, h the Huber function of
    the module docstring."""
    v = ca.fmax(0, shift - g)
    return ca.sum1(ca.if_else(v <= 1, v**2, 2 * v - 1))


class ConstraintGraph:
    """The Functions a constrained search calls, built from one horizon graph on first use
    (each one costs graph-building time; an unconstrained run builds none of them).

    All take the objective's inputs (graph.INPUT_NAMES) then CON_INPUT_NAMES:

    * ``values``: -> J, g (ncon*H,), margin, mu, sd (ncon, H), P (shift 0), s (ncon,); one forward
      pass;
    * ``derivs(form)``: -> J, dJ/dtheta (n_params,), r, dr/dtheta (rows, n_params) for the
      rows r of ``form`` (g, or s for 'smooth'): IPOPT's first derivatives, one forward and
      one (multi-direction) reverse pass;
    * ``penalised``: with rho, shift -> F = J + rho P_shift, dF/dtheta, P_shift.
    """

    def __init__(self, ins, names, theta, J, Ms, Ss, problem, ncon: int):
        A = ca.MX.sym("con_A", ncon, problem.n_aug)
        lo, hi, z = ca.MX.sym("con_lo", ncon), ca.MX.sym("con_hi", ncon), ca.MX.sym("con_z")
        self.ncon, self.H = ncon, len(Ms)
        self._theta, self._J = theta, J
        self._ins = [*ins, A, lo, hi, z]
        self._names = [*names, *CON_INPUT_NAMES]
        self._mu, self._sd, self._margin, self._g, self._soft = horizon_margins(
            problem, Ms, Ss, [A, lo, hi, z])
        self._cache: dict = {}

    def _get(self, name: str, build):
        if name not in self._cache:
            self._cache[name] = build()
        return self._cache[name]

    @property
    def values(self) -> ca.Function:
        return self._get("values", lambda: ca.Function(
            "constraint_values", self._ins,
            [self._J, self._g, self._margin, self._mu, self._sd, penalty(self._g, 0.0),
             self._soft],
            self._names, ["J", "g", "margin", "mu", "sd", "P", "s"]))

    @property
    def seeded(self) -> ca.Function:
        """-> J, mu, sd (ncon, H) and d[J; S]/dtheta (1 + ncon, n_params) with
        S_j = sum_t (seed_mu_jt mu_jt + seed_sd_jt sd_jt): one forward and one
        (1 + ncon)-direction reverse pass, the 'cdf' form's derivatives (tail_mass.py)."""
        def build():
            smu = ca.MX.sym("seed_mu", self.ncon, self.H)
            ssd = ca.MX.sym("seed_sd", self.ncon, self.H)
            S = ca.sum2(smu * self._mu + ssd * self._sd)
            return ca.Function("constraint_seeded", [*self._ins, smu, ssd],
                               [self._J, self._mu, self._sd,
                                ca.jacobian(ca.vertcat(self._J, S), self._theta)],
                               [*self._names, "seed_mu", "seed_sd"],
                               ["J", "mu", "sd", "dJS_dtheta"])
        return self._get("seeded", build)

    def derivs(self, form: str = "step") -> ca.Function:
        if form not in CONSTRAINT_FORMS[:2]:  # 'cdf' takes its derivatives from ``seeded``
            raise ValueError(f"derivs is for the forms {CONSTRAINT_FORMS[:2]}, got {form!r}")
        rows = self._g if form == "step" else self._soft
        return self._get(f"derivs_{form}", lambda: ca.Function(
            f"constraint_derivs_{form}", self._ins,
            [self._J, ca.gradient(self._J, self._theta), rows,
             ca.jacobian(rows, self._theta)],
            self._names, ["J", "dJ_dtheta", "rows", "drows_dtheta"]))

    @property
    def penalised(self) -> ca.Function:
        def build():
            rho, shift = ca.MX.sym("rho"), ca.MX.sym("shift")
            P = penalty(self._g, shift)
            F = self._J + rho * P
            return ca.Function("penalised_value_grad", [*self._ins, rho, shift],
                               [F, ca.gradient(F, self._theta), P],
                               [*self._names, "rho", "shift"], ["F", "dF_dtheta", "P"])
        return self._get("penalised", build)
