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
# # 2. Moment matching against Monte Carlo
#
# Long-term prediction pushes a Gaussian through three maps and replaces each output by the
# Gaussian with the same mean and covariance (exact first two moments, PILCO):
#
# * the GP dynamics model at a Gaussian input (paper Eq. 7 averaged over x; `gp_moments.py`),
# * the sin/cos augmentation of the angles (`trig.py`),
# * the squashing of the policy output u = u_max (9 sin v + sin 3v) / 8 (`squash.py`).
#
# Each block below is compared with Monte Carlo samples: the moments agree within a few
# Monte Carlo standard errors, and a histogram shows the samples against the matched
# Gaussian (the output need not be Gaussian; only its first two moments are matched).

# %%
import time

import matplotlib.pyplot as plt
import numpy as np

from aepilco_sym.blocks import squash_function, trig_function
from aepilco_sym.gp import gp_from_hyp

from _common import QUICK, show, table

t_start = time.perf_counter()
rng = np.random.default_rng(0)
n_mc = 20_000 if QUICK else 400_000


def mc_check(name, M, S, samples, k=5.0):
    """Assert MC mean and covariance within k standard errors; return a table row."""
    n = len(samples)
    m_mc = samples.mean(0)
    S_mc = np.cov(samples.T).reshape(len(M), len(M))
    se_m = np.sqrt(np.diag(S) / n)
    c = samples - M
    # standard error of each covariance entry: std of the products / sqrt(n)
    se_S = np.sqrt(np.var(c[:, :, None] * c[:, None, :], axis=0) / n)
    z_m = np.max(np.abs(m_mc - M) / se_m)
    z_S = np.max(np.abs(S_mc - S) / (se_S + 1e-300))
    assert z_m < k and z_S < k, (name, z_m, z_S)
    return [name, float(np.max(np.abs(m_mc - M))), float(np.max(np.abs(S_mc - S))),
            float(z_m), float(z_S)]


def hist(ax, samples, mean, var, title):
    ax.hist(samples, bins=80, density=True, alpha=0.5, label="Monte Carlo")
    xs = np.linspace(samples.min(), samples.max(), 300)
    ax.plot(xs, np.exp(-(xs - mean) ** 2 / (2 * var)) / np.sqrt(2 * np.pi * var),
            label="moment-matched Gaussian")
    ax.set_title(title, fontsize=9)


rows = []
fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))

# %% [markdown]
# ## GP prediction at a Gaussian input
# f ~ GP posterior, x ~ N(m, S). The matched moments are those of f(x) with both sources of
# randomness: Var[f(x)] = E_x[var f(x)] + Var_x[mean f(x)] (latent f, no observation noise).
# Monte Carlo: draw x, then f(x) ~ N(mean(x), var(x)) independently per output (the GP's
# outputs are independent given x, so their covariance comes only through x).

# %%
N, D, E = (30, 3, 2) if QUICK else (80, 3, 2)
Xtr = rng.standard_normal((N, D))
Ytr = np.column_stack([np.sin(Xtr @ rng.standard_normal(D)) for _ in range(E)])
Ytr += 0.05 * rng.standard_normal(Ytr.shape)
hyp = np.vstack([np.zeros((D, E)), np.zeros((1, E)), np.full((1, E), np.log(0.1))])
gp = gp_from_hyp(Xtr, Ytr, hyp)
m = np.array([0.3, -0.2, 0.1])
A = rng.standard_normal((D, D)) * 0.4
S = A @ A.T + 0.05 * np.eye(D)
M_gp, S_gp, io_cov = gp.predict_moments(m, S)

xs = rng.multivariate_normal(m, S, size=n_mc)
mu, var = gp.predict(xs)
fs = mu + np.sqrt(var) * rng.standard_normal(mu.shape)
rows.append(mc_check("GP f(x)", M_gp, S_gp, fs))
# the input-output covariance Cov[x, f(x)]
io_mc = ((xs - xs.mean(0)).T @ (fs - fs.mean(0))) / (n_mc - 1)
assert np.allclose(io_mc, io_cov, atol=6 * np.sqrt(np.max(np.diag(S)) * np.max(np.diag(S_gp))
                                                 / n_mc))
hist(axes[0], fs[:, 0], M_gp[0], S_gp[0, 0], "GP output f_1(x), x ~ N(m, S)")

# %% [markdown]
# ## Trig augmentation
# For an angle a ~ N(mu, v): E[sin a] = exp(-v/2) sin mu, E[cos a] = exp(-v/2) cos mu; the
# second moments follow from product-to-sum identities (and across several angles).

# %%
m_th = np.array([0.5, 2.5])  # two angles, correlated
S_th = np.array([[0.6, 0.3], [0.3, 0.9]])
M_tr, S_tr, C_tr = (np.array(v) for v in trig_function(2, (0, 1))(m_th, S_th))
M_tr = M_tr.ravel()
a = rng.multivariate_normal(m_th, S_th, size=n_mc)
ys = np.column_stack([np.sin(a[:, 0]), np.cos(a[:, 0]), np.sin(a[:, 1]), np.cos(a[:, 1])])
rows.append(mc_check("sin/cos", M_tr, S_tr, ys))
# C = S^-1 Cov[a, y]
cov_ay = ((a - a.mean(0)).T @ (ys - ys.mean(0))) / (n_mc - 1)
assert np.allclose(S_th @ C_tr, cov_ay, atol=5 * np.sqrt(np.max(np.diag(S_th)) / n_mc))
hist(axes[1], ys[:, 1], M_tr[1], S_tr[1, 1], "cos a, a ~ N(0.5, 0.6)")

# %% [markdown]
# ## Squashing
# u = u_max (9 sin v + sin 3v) / 8 keeps |u| <= u_max; for v ~ N(m, s^2) its moments follow
# from those of sin of a Gaussian. A wide v gives a strongly non-Gaussian (bimodal) u.

# %%
u_max = (10.0,)
m_v, S_v = np.array([0.4]), np.array([[1.5]])
M_sq, S_sq, C_sq = (np.array(v) for v in squash_function(u_max)(m_v, S_v))
vs = rng.normal(m_v[0], np.sqrt(S_v[0, 0]), size=n_mc)
us = (u_max[0] * (9 * np.sin(vs) + np.sin(3 * vs)) / 8)[:, None]
rows.append(mc_check("squash", M_sq.ravel(), S_sq, us))
assert np.all(np.abs(us) <= u_max[0] + 1e-12)
hist(axes[2], us[:, 0], M_sq.ravel()[0], S_sq[0, 0], "u = squash(v), v ~ N(0.4, 1.5)")

# %%
print(f"Monte Carlo with n = {n_mc} samples (assertion: every |error| < 5 standard errors)")
table(["block", "max|dM|", "max|dS|", "z mean", "z cov"], rows)
for ax in axes:
    ax.legend(fontsize=7)
fig.tight_layout()
path = show(fig, "02_moment_matching.png")
print(f"figure: {path}")
print(f"notebook 2 done in {time.perf_counter() - t_start:.1f} s")
