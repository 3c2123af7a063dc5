"""The 'cdf' form of the chance constraints: the predicted probability of leaving the bounds,
exactly, for one Gaussian or an equal-weight mixture of K (start_mixture.py).

With component k's prediction s_kt ~ N(mu_kt, sd_kt^2) of a constrained quantity at step t
(constraints.py) the probability outside [lo, hi] is

    T_kt = Phi((lo - mu_kt) / sd_kt) + Phi((mu_kt - hi) / sd_kt),

and the mixture's is P_t = (1/K) sum_k T_kt. The chance constraint P_t <= eps is written as
the margin q_t = 1 - P_t / eps >= 0 (1: no mass outside, 0: exactly eps, < 0: more). Unlike
the bounds mu +- z sd (which give each tail eps/2 and each component its own eps), this is
the mixture's own probability: a component may put more than eps outside while the others
put less. IPOPT sees one row per constraint, the soft minimum of q over the horizon
(constraints.TAU), conservative as in the 'smooth' form; the BFGS penalty is on every q_t.

Derivatives come from one seeded reverse pass per component (ConstraintGraph.seeded): for
a scalar S = sum_t c_t q_t, dS/dmu_kt = -(c_t / (eps K)) dT_kt/dmu_kt and likewise for sd,
with dT/dmu = (phi(b) - phi(a)) / sd and dT/dsd = -(a phi(a) + b phi(b)) / sd,
a = (lo - mu) / sd, b = (mu - hi) / sd.
"""

from __future__ import annotations

import numpy as np
from scipy.special import log_ndtr

_SQRT_2PI = np.sqrt(2 * np.pi)


def component_tails(mu, sd, lo, hi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """T (K, ncon, H) and its partials dT/dmu, dT/dsd (same shape) from mu, sd (K, ncon, H)
    and the bounds lo, hi (ncon,)."""
    mu, sd = np.asarray(mu, float), np.asarray(sd, float)
    lo, hi = (np.asarray(v, float)[None, :, None] for v in (lo, hi))
    a, b = (lo - mu) / sd, (mu - hi) / sd
    T = np.exp(log_ndtr(a)) + np.exp(log_ndtr(b))
    pa, pb = np.exp(-a * a / 2) / _SQRT_2PI, np.exp(-b * b / 2) / _SQRT_2PI
    return T, (pb - pa) / sd, -(a * pa + b * pb) / sd


def cdf_margins(mu, sd, lo, hi, eps: float):
    """q (ncon, H) = 1 - P_t / eps for the K components' mu, sd (K, ncon, H), and the
    partials dq/dmu, dq/dsd (K, ncon, H) (each component's own)."""
    T, dmu, dsd = component_tails(mu, sd, lo, hi)
    K = T.shape[0]
    return 1 - T.mean(axis=0) / eps, -dmu / (eps * K), -dsd / (eps * K)


def soft_min(q, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """s_j = -tau ln sum_t exp(-q_jt / tau) (ncon,) and its weights ds_j/dq_jt (ncon, H),
    the softmax of -q / tau (they sum to 1 per row)."""
    q = np.asarray(q, float)
    low = q.min(axis=1, keepdims=True)
    e = np.exp(-(q - low) / tau)
    total = e.sum(axis=1, keepdims=True)
    return (low - tau * np.log(total)).ravel(), e / total






def huber(v) -> tuple[float, np.ndarray]:
    """sum_i h(v_i) and h'(v) for violations v >= 0, h(v) = v^2 (v <= 1), 2 v - 1 beyond:
    the penalty of constraints.penalty, here on the margins q."""
    v = np.asarray(v, float)
    return float(np.sum(np.where(v <= 1, v**2, 2 * v - 1))), np.where(v <= 1, 2 * v, 2.0)


__all__ = ["cdf_margins", "component_tails", "huber", "soft_min"]
