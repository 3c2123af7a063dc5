"""The exploration term's derivative by the paper's closed form (Eqs 13-16).

    d ln|Sigma_t| / d theta = (1/|Sigma_t|) * d|Sigma_t|/d theta                      (13-14)
    d|Sigma_t| / d theta    = sum_ij (|Sigma_t| Sigma_t^-1)_ji dSigma_t,ij / d theta    (15-16)

with dSigma_t/dtheta the exact Jacobian of the predicted covariances (Eq. 17's chain through
the policy and the moment matching, here by CasADi AD). tests/ compare the result with AD of
ln|Sigma_t| itself and with finite differences.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def sigma_jacobian_function(objective) -> ca.Function:
    """Function (theta) -> (Sigma (D0, D0*H), dvec(Sigma)/dtheta (D0*D0*H, n_params))."""
    theta = ca.MX.sym("theta", objective.n_params)
    out = objective.functions.breakdown(theta, *objective.data_args())
    Sig = out[5]
    return ca.Function("sigma_jacobian", [theta], [Sig, ca.jacobian(ca.vec(Sig), theta)],
                       ["theta"], ["Sigma", "dSigma_dtheta"])


def exploration_gradient_closed_form(objective, theta) -> np.ndarray:
    """d/dtheta of sum_t ln|Sigma_t| (n_params,) by Eqs 13-16; also returns per-step rows.

    Returns an (H, n_params) array: row t-1 is d ln|Sigma_t| / d theta.
    """
    D0, H = objective.problem.n_state, objective.H
    Sig, dSig = sigma_jacobian_function(objective)(np.asarray(theta, float))
    Sig = np.array(Sig)
    dSig = np.array(dSig).reshape(D0, D0 * H, -1, order="F")  # vec column-major by (row, col)
    rows = []
    for t in range(H):
        St = Sig[:, t * D0:(t + 1) * D0]
        dSt = dSig[:, t * D0:(t + 1) * D0, :]  # (D0, D0, n_params)
        det = np.linalg.det(St)
        adj_like = det * np.linalg.inv(St)  # Eq. 16: d|S|/dS = |S| S^-1 (transposed)
        ddet = np.einsum("ji,ijp->p", adj_like, dSt)  # Eq. 15
        rows.append(ddet / det)  # Eq. 14
    return np.array(rows)
