# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 3. The derivative of the exploration term
#
# The paper differentiates the exploration term by hand (Eqs 13-17):
#
#     d ln|Sigma_t| / d theta = (1 / |Sigma_t|) d|Sigma_t| / d theta                (13-14)
#     d|Sigma_t| / d theta    = sum_ij (|Sigma_t| Sigma_t^-1)_ji dSigma_t,ij / d theta (15-16)
#
# i.e. d ln|Sigma| = tr(Sigma^-1 dSigma), with dSigma_t/dtheta the chain of Eq. 17 through
# the policy and the moment matching of every earlier step. Here three routes to the same
# number are compared over several theta:
#
# * **AD**: CasADi's reverse mode of sum_t ln|Sigma_t| (the Cholesky log-determinant),
# * **closed form**: Eqs 13-16 on the exact Jacobian dSigma_t/dtheta
#   (`aepilco_sym.objective.exploration_gradient_closed_form`),
# * **finite differences**: central differences of sum_t ln|Sigma_t|.

# %%
import time

import casadi as ca
import matplotlib.pyplot as plt
import numpy as np

import aepilco_sym as ae
from aepilco_sym.objective import exploration_gradient_closed_form
from aepilco_sym.problems import CARTPOLE

from _common import QUICK, cartpole_gp_data, show, table

t_start = time.perf_counter()
rng = np.random.default_rng(0)
N, nc, H, n_theta = (25, 5, 6, 3) if QUICK else (100, 20, 20, 6)
X, Y, hyp = cartpole_gp_data(rng, N, angle_range=4.0)
obj = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=nc, H=H, backend="graph",
                        seed=0)
print(f"cart pole, N = {N}, {nc} centres, H = {H}: {obj.n_params} parameters")

# %% [markdown]
# AD of sum_t ln|Sigma_t|: the objective's breakdown as a symbolic function of theta.

# %%
theta_sym = ca.MX.sym("theta", obj.n_params)
LD = obj.functions.breakdown(theta_sym, *obj.data_args())[3]
ld_fun = ca.Function("sum_logdet", [theta_sym], [ca.sum1(LD), ca.gradient(ca.sum1(LD),
                                                                          theta_sym)])


def sum_logdet(th):
    return float(ld_fun(th)[0])


def fd_gradient(th, h=1e-5):
    g = np.empty_like(th)
    for i in range(len(th)):
        e = np.zeros_like(th)
        e[i] = h
        g[i] = (sum_logdet(th + e) - sum_logdet(th - e)) / (2 * h)
    return g


def rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


# %% [markdown]
# Several parameter vectors: the initial policy and random perturbations of it (larger
# perturbations make the predicted covariances less isotropic).

# %%
rows = []
theta0 = obj.initial_params()
for k in range(n_theta):
    th = theta0 + (0.3 * k) * rng.standard_normal(theta0.shape)
    g_ad = np.array(ld_fun(th)[1]).ravel()
    g_cf = exploration_gradient_closed_form(obj, th).sum(0)
    g_fd = fd_gradient(th)
    rows.append([k, sum_logdet(th), float(np.linalg.norm(g_ad)), rel(g_cf, g_ad),
                 rel(g_fd, g_ad), rel(g_fd, g_cf)])
    # live checks: the closed form is exact, finite differences to their truncation error
    assert rel(g_cf, g_ad) < 1e-8, rows[-1]
    assert rel(g_fd, g_ad) < 1e-4, rows[-1]
table(["theta", "sum ln|S|", "|grad|", "cf vs AD", "FD vs AD", "FD vs cf"], rows)

# %% [markdown]
# Per step: the closed form's rows are d ln|Sigma_t|/dtheta for each t, and their sum is the
# gradient of the exploration term. The first step depends on theta only through the first
# action, later steps through the whole chain of Eq. 17. Below, the three routes step by step
# at the initial policy: AD as the Jacobian of (ln|Sigma_1|, ..., ln|Sigma_H|), the closed
# form's rows, and central differences of the same vector.

# %%
ld_steps = ca.Function("logdet_steps", [theta_sym], [LD])
ld_jac = ca.Function("logdet_jacobian", [theta_sym], [ca.jacobian(LD, theta_sym)])


def fd_jacobian(th, h=1e-5):
    cols = []
    for i in range(len(th)):
        e = np.zeros_like(th)
        e[i] = h
        cols.append((np.array(ld_steps(th + e)) - np.array(ld_steps(th - e))).ravel()
                    / (2 * h))
    return np.column_stack(cols)


rows_t = exploration_gradient_closed_form(obj, theta0)  # (H, n_params)
ad_t = np.array(ld_jac(theta0))
fd_t = fd_jacobian(theta0)
assert rows_t.shape == ad_t.shape == fd_t.shape == (H, obj.n_params)
norm_t = np.linalg.norm(ad_t, axis=1)
err_cf = np.linalg.norm(rows_t - ad_t, axis=1) / norm_t
err_fd = np.linalg.norm(fd_t - ad_t, axis=1) / norm_t
table(["step t", "|grad_t|", "cf vs AD", "FD vs AD"],
      [[t + 1, float(norm_t[t]), float(err_cf[t]), float(err_fd[t])] for t in range(H)])
# live checks, step by step: the closed form is exact; FD to its truncation and rounding
# error, which is about the same size at every step (the rounding of ln|Sigma_t| over h), so it
# is bounded against the largest step's gradient
assert np.all(err_cf < 1e-8), err_cf
assert np.all(err_fd * norm_t < 1e-3 * norm_t.max()), err_fd
assert rel(rows_t.sum(0), np.array(ld_fun(theta0)[1]).ravel()) < 1e-8  # rows sum to the gradient

fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 3.4))
steps = np.arange(1, H + 1)
ax0.plot(steps, norm_t, "-", lw=3, alpha=0.4, label="AD")
ax0.plot(steps, np.linalg.norm(rows_t, axis=1), "o", mfc="none", label="closed form (Eqs 13-17)")
ax0.plot(steps, np.linalg.norm(fd_t, axis=1), "x", label="finite differences")
ax0.set(xlabel="step t", ylabel="|d ln|Sigma_t| / d theta|", title="size of each step's gradient")
ax0.legend(fontsize=8)
ax1.semilogy(steps, np.maximum(err_cf, 1e-17), "o-", label="closed form vs AD")
ax1.semilogy(steps, err_fd, "x-", label="finite differences vs AD")
ax1.set(xlabel="step t", ylabel="relative difference", title="distance from AD, per step")
ax1.legend(fontsize=8)
fig.tight_layout()
show(fig, "03_exploration_derivative.png")

# %% [markdown]
# **Reading.** AD and the paper's closed form agree to round-off (1e-13..1e-9): Eqs 13-16 are
# correct and add nothing AD does not already give, while costing a full Jacobian
# dSigma/dtheta (D0^2 H rows) instead of one reverse sweep. Finite differences agree to their
# truncation and rounding error: ~1e-8 relative in general, up to ~3e-5 at the initial
# policy of the full-size run, whose clustered centres make the RBF weights' solve
# ill-conditioned (sum ln|Sigma_t| then carries rounding noise; h = 1e-5 is about the best
# step there, 1e-4 and 1e-6 are both worse). Per step that noise is about the same at every t,
# so relative to the small gradients of the first steps it is largest (up to ~5e-4 at t = 1
# in the full-size run).

# %%
print(f"notebook 3 done in {time.perf_counter() - t_start:.1f} s")
