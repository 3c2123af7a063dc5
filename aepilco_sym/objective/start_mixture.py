"""The start distribution N(m0, S0) split into an equal-weight mixture of 2 D0 + 1 Gaussians.

Moment matching carries one Gaussian through the horizon, so J from N(m0, S0) is blind to a
minority of start states the policy fails from: their rollouts leave the unimodal prediction
instead of widening it (cart pole: 9 of 100 starts fail while J from S0 predicts success).
Averaging J over components spread through S0 lets the search see those starts.

Components (L = chol(S0), L_i its columns, K = 2 D0 + 1, lam in (0, 1)):

    centre m0 and m0 +- a L_i (i = 1..D0), each with covariance (1 - lam) S0,
    a = sqrt(lam K / 2),

so the mixture's mean is m0 and its covariance (1 - lam) S0 + (2 a^2 / K) S0 = S0 exactly:
lam is the share of the start variance moved from the components' own covariance into the
spread of their means (lam = 1/2: means at +-1.5 sd for D0 = 4).
"""

from __future__ import annotations

import math

import numpy as np


def check_share(lam) -> float:
    """lam as a float, 0 (off) or in (0, 1); ValueError naming the value otherwise."""
    if isinstance(lam, bool) or not isinstance(lam, (int, float)) or not math.isfinite(lam) \
            or not 0 <= lam < 1:
        raise ValueError(f"start_mixture must be 0 (off) or a share in (0, 1), got {lam!r}")
    return float(lam)


def start_components(m0, S0, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Means (K, D0) and covariances (K, D0, D0) of the K = 2 D0 + 1 components (module
    docstring); equal weights 1/K. S0 must be symmetric positive definite."""
    lam = check_share(lam)
    m0 = np.asarray(m0, float).ravel()
    S0 = np.asarray(S0, float)
    D0 = m0.size
    if lam == 0:
        raise ValueError("start_mixture 0 means no mixture; ask for components with lam > 0")
    try:
        L = np.linalg.cholesky(S0)
    except np.linalg.LinAlgError:
        raise ValueError("the start covariance S0 is not positive definite, so it cannot be "
                         "split into a mixture") from None
    K = 2 * D0 + 1
    a = math.sqrt(lam * K / 2)
    shifts = [np.zeros(D0)] + [s * a * L[:, i] for i in range(D0) for s in (1.0, -1.0)]
    means = m0 + np.array(shifts)
    covs = np.repeat(((1 - lam) * S0)[None], K, axis=0)
    return means, covs


def mixture_moments(means, covs) -> tuple[np.ndarray, np.ndarray]:
    """Mean (..., D) and covariance (..., D, D) of an equal-weight mixture whose components
    are along the first axis: means (K, ..., D), covs (K, ..., D, D)."""
    means, covs = np.asarray(means, float), np.asarray(covs, float)
    m = means.mean(axis=0)
    d = means - m
    return m, covs.mean(axis=0) + np.einsum("k...i,k...j->...ij", d, d) / len(means)


__all__ = ["check_share", "mixture_moments", "start_components"]
