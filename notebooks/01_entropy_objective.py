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
# # 1. The entropy objective and the sign question
#
# AEPILCO adds the entropy of the predicted state distribution to PILCO's expected cost.
# For a Gaussian x ~ N(m, Sigma) in D dimensions (paper Eqs 8-11)
#
#     h(x) = -E[ln p(x)] = D/2 (1 + ln 2 pi) + 1/2 ln|Sigma|,
#
# so, up to constants that do not depend on the policy parameters theta, the entropy of the
# predicted state at step t is 1/2 ln|Sigma_t|; the objective only needs ln|Sigma_t|.
#
# Eq. 12 prints J = sum_t E[c(x_t)] + alpha sum_t ln|Sigma_t| (minimised), while the text says
# the entropy term is maximised and a larger alpha explores more. The package reads the text
# (alpha > 0 rewards entropy, J = sum E[c] - alpha sum ln|Sigma_t|); `literal_sign=True`
# gives Eq. 12 as printed. Below we show what each reading does to the predicted spread.
#
# Set `AEPILCO_NOTEBOOK_QUICK=1` for reduced sizes.

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
from scipy.stats import multivariate_normal

import aepilco_sym as ae
from aepilco_sym.gp import GPTrainSettings, fit_gp
from aepilco_sym.learning import data_from_rollouts, optimize_policy
from aepilco_sym.plant import random_policy, simulate
from aepilco_sym.problems import CARTPOLE

from _common import QUICK, show, table

t_start = time.perf_counter()
rng = np.random.default_rng(0)

# %% [markdown]
# ## Entropy of a Gaussian: only ln|Sigma| depends on the covariance
# Check the closed form against scipy for random covariances, and that two covariances with
# the same determinant have the same entropy.

# %%
for D in (1, 4, 6):
    A = rng.standard_normal((D, D))
    Sigma = A @ A.T + 0.1 * np.eye(D)
    h_closed = D / 2 * (1 + np.log(2 * np.pi)) + 0.5 * np.linalg.slogdet(Sigma)[1]
    h_scipy = multivariate_normal(np.zeros(D), Sigma).entropy()
    print(f"D={D}: closed form {h_closed:.12f}  scipy {h_scipy:.12f}")
    assert abs(h_closed - h_scipy) < 1e-10
    Q, _ = np.linalg.qr(rng.standard_normal((D, D)))  # rotation: same determinant
    assert abs(multivariate_normal(np.zeros(D), Q @ Sigma @ Q.T).entropy() - h_scipy) < 1e-10

# %% [markdown]
# ## A cart-pole dynamics model from random rollouts
# One (quick) or two random rollouts on the true plant, a GP trained on them.

# %%
p = CARTPOLE
H = 15 if QUICK else p.horizon
n_roll = 1 if QUICK else 2
rolls = [simulate(p, rng.multivariate_normal(p.m0, p.S0), random_policy(p, rng), p.horizon, rng)
         for _ in range(n_roll)]
X, Y = data_from_rollouts(p, rolls)
gp = fit_gp(X, Y, seed=0, settings=GPTrainSettings(max_iter=40 if QUICK else 200))
print(f"GP on N = {gp.N} transitions; horizon H = {H}")

# %% [markdown]
# ## J from the core's Functions
# `breakdown` returns the per-step E[c_t] and ln|Sigma_t|; J is their weighted sum.

# %%
nc = 10 if QUICK else 50
alpha = 0.3
objs = {name: ae.make_objective(p, None, None, gp=gp, alpha=a, n_centres=nc, H=H, seed=1,
                                literal_sign=lit)
        for name, a, lit in (("PILCO (alpha=0)", 0.0, False),
                             ("reward entropy (default)", alpha, False),
                             ("Eq. 12 as printed", alpha, True))}
theta0 = objs["PILCO (alpha=0)"].initial_params()
for name, obj in objs.items():
    b = obj.breakdown(theta0)
    sign = 1.0 if name == "Eq. 12 as printed" else -1.0
    J_rebuilt = b["Ec"].sum() + sign * obj.alpha * b["logdet"].sum()
    print(f"{name:26} J = {b['J']:.6f} = sum E[c] {b['Ec'].sum():.6f} "
          f"{'+' if sign > 0 else '-'} {obj.alpha} * sum ln|Sigma| {b['logdet'].sum():.4f}")
    assert abs(J_rebuilt - b["J"]) <= 1e-12 * max(1.0, abs(b["J"]))
    # ln|Sigma_t| is the Cholesky log-determinant of the predicted covariance
    ld = [np.linalg.slogdet(S)[1] for S in b["Sigma"]]
    assert np.allclose(ld, b["logdet"], rtol=1e-9, atol=1e-9)

# %% [markdown]
# The two readings differ only in the sign of the exploration gradient:
# grad J_default - grad J_literal = -2 alpha grad sum ln|Sigma_t|.

# %%
g = {name: obj.value_and_grad(theta0)[1] for name, obj in objs.items()}
g_pilco = g["PILCO (alpha=0)"]
g_ld = (g["Eq. 12 as printed"] - g_pilco) / alpha  # = grad sum ln|Sigma_t|
lhs = g["reward entropy (default)"] - g["Eq. 12 as printed"]
# equal up to rounding (amplified by the ill-conditioned RBF weights at the start)
assert np.linalg.norm(lhs + 2 * alpha * g_ld) <= 1e-6 * np.linalg.norm(lhs)
assert np.linalg.norm(g_ld) > 0

# %% [markdown]
# ## What each sign does to the predicted spread
# Optimise the same starting policy a few iterations under each objective and compare
# sum_t ln|Sigma_t| (the predicted state entropy, up to constants) and the expected cost.

# %%
iters = 8 if QUICK else 40
results = {}
for name, obj in objs.items():
    res = optimize_policy(obj, theta0, max_iter=iters)
    b = obj.breakdown(res.theta)
    results[name] = (res, b)
    assert res.J <= res.J0 + 1e-12  # the best point seen is never worse than the start
table(["objective", "J0", "J", "sum E[c]", "sum ln|S_t|"],
      [[short, r.J0, r.J, b["Ec"].sum(), b["logdet"].sum()]
       for short, (r, b) in zip(("PILCO", "reward", "literal"), results.values(),
                                strict=True)], fmt="{:>14}")

ld_reward = results["reward entropy (default)"][1]["logdet"].sum()
ld_literal = results["Eq. 12 as printed"][1]["logdet"].sum()
ld_pilco = results["PILCO (alpha=0)"][1]["logdet"].sum()
print(f"sum ln|Sigma_t|: reward {ld_reward:.3f} > PILCO {ld_pilco:.3f} > literal {ld_literal:.3f}?")
# the reading in the text spreads the prediction; the printed sign shrinks it
assert ld_reward > ld_pilco > ld_literal

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
t = np.arange(1, H + 1) * p.dt
for name, (_r, b) in results.items():
    ax.plot(t, b["logdet"], "-o", ms=3, label=name)
ax.set(xlabel="time (s)", ylabel="ln|Sigma_t|",
       title=f"cart pole: predicted spread after {iters} iterations (alpha = {alpha})")
ax.legend(fontsize=8)
fig.tight_layout()
show(fig, "01_sign_logdet.png")

# %% [markdown]
# **Reading.** With the default sign (alpha > 0 rewards entropy) the optimiser trades some
# expected cost for a wider predicted state distribution; with the sign as printed in Eq. 12
# it narrows it, i.e. it is a *less* exploratory PILCO. Only the first matches the paper's
# description ("a larger alpha explores more").

# %%
print(f"notebook 1 done in {time.perf_counter() - t_start:.1f} s")
