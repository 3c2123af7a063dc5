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
# # 6. A scale-free exploration term: the model's expected information gain
#
# The paper's term, sum_t ln|Sigma_t|, has units: it changes by 2 ln(k) per state dimension
# when a state is measured in other units scaled by k, and it mixes what the model does not
# know with what the dynamics spread. On the cart pole it moved by about 1400 nats between
# policies while the expected cost moved by at most 33 (REPRODUCTION.md), so no fixed alpha
# carries over between systems. This notebook derives a term without units from quantities
# the moment matching already forms, and checks it three ways.
#
# **Derivation.** Output a of the GP has the latent posterior variance at a deterministic
# input x
#
#     var f_a(x) = sf_a^2 - k_a(x)^T iK_a k_a(x),      iK_a = (K_a + sn_a^2 I)^-1.
#
# A new observation y = f_a(x) + eps, eps ~ N(0, sn_a^2), tells the model about f_a(x)
#
#     I(y; f_a(x)) = 1/2 ln(1 + var f_a(x) / sn_a^2)   nats
#
# (the mutual information of two jointly Gaussian scalars). At step t the input is
# x_t ~ N(m_t, S_t), and the expected posterior variance is
#
#     V_a,t = E_x[var f_a(x)] = sf_a^2 - tr(iK_a E_x[k_a(x) k_a(x)^T]) = sf_a^2 - tr(iK_a Q_aa),
#
# with Q_aa the very matrix of the predictive covariance S_aa (PILCO's gp0): the term costs no
# extra N^2 work. Plugging V into the information of one observation gives
#
#     I_t = sum_a 1/2 ln(1 + V_a,t / sn_a^2),      J = sum_t E[c_t] - alpha sum_t I_t.
#
# I_t is dimensionless (a ratio of variances of the same output), non-negative, zero where
# the model is certain, and bounded by 1/2 ln(1 + sf^2/sn^2) per output: what a trajectory can
# still teach the model. By Jensen (ln is concave) it is an upper bound of the expected
# information E_x[1/2 ln(1 + var f(x)/sn^2)], exact when S_t = 0; the check below measures the
# gap.

# %%
import time

import casadi as ca
import numpy as np
from matplotlib import pyplot as plt

import aepilco_sym as ae
from aepilco_sym.blocks.gp_moments import gp_moments_expr
from aepilco_sym.problems import CARTPOLE

from _common import QUICK, cartpole_gp_data, show, table

t_start = time.perf_counter()
rng = np.random.default_rng(0)
N, nc, H, n_mc = (40, 5, 10, 20_000) if QUICK else (150, 20, 30, 200_000)
X, Y, hyp = cartpole_gp_data(rng, N, angle_range=3.0)
gp = ae.gp.gp_from_hyp(X, Y, hyp)
D, E = gp.D, gp.E
print(f"cart pole dynamics GP: N = {N}, D = {D}, E = {E}")

m_s, S_s = ca.MX.sym("m", D), ca.MX.sym("S", D, D)
*_, V_s = gp_moments_expr(m_s, S_s, ca.DM(gp.X), ca.DM(gp.beta), ca.DM(gp.hyp),
                          ca.DM(gp.iK_stacked()), epistemic=True)
V_fun = ca.Function("V", [m_s, S_s], [V_s])
sn2 = np.exp(2 * gp.hyp[-1])
sf2 = np.exp(2 * gp.hyp[-2])

# %% [markdown]
# **Check 1: V against Monte Carlo**, for input distributions centred on a training input
# (the model knows it), half-way out, and far from the data, each with a small and a large
# spread.

# %%
rows = []
centre = X.mean(0)
for where, shift in (("at data", 0.0), ("half out", 1.5), ("far", 4.0)):
    for spread in (0.05, 0.5):
        m = X[0] + shift * (X[0] - centre) / np.linalg.norm(X[0] - centre)
        S = spread**2 * np.eye(D)
        V = np.array(V_fun(m, S)).ravel()
        xs = rng.multivariate_normal(m, S, n_mc)
        _, var = gp.predict(xs)
        mc, se = var.mean(0), var.std(0) / np.sqrt(n_mc)
        info_ours = 0.5 * np.log1p(V / sn2).sum()
        info_mc = (0.5 * np.log1p(var / sn2)).sum(1).mean()
        rows.append([where, spread, float(V.max()), float(np.max(np.abs(mc - V) / se)),
                     info_ours, info_mc])
        assert np.all(np.abs(mc - V) < 5 * se + 1e-15), (where, spread, mc, V)
        assert info_ours >= info_mc - 1e-9  # Jensen: ours bounds the expected information
table(["input", "spread", "max V_a", "|MC-V|/se", "I (ours)", "E[I] (MC)"], rows)
assert rows[0][2] < rows[-1][2]  # the model is more certain at its data than far from it

# %% [markdown]
# **A picture**: V_a along a line from the data's centre out of it, for a deterministic and a
# spread input, against the prior variance sf_a^2 (the model knows nothing) and the noise
# variance sn_a^2 (one more observation of the same point).

# %%
s_line = np.linspace(-3, 6, 25 if QUICK else 121)
direction = (X[0] - centre) / np.linalg.norm(X[0] - centre)
curves = {sp: np.array([np.array(V_fun(centre + s * direction, sp**2 * np.eye(D))).ravel()
                        for s in s_line]) for sp in (0.0, 0.5)}
fig, axes = plt.subplots(1, E, figsize=(3.2 * E, 3), sharex=True)
for a, ax in enumerate(axes):
    for sp, c in curves.items():
        ax.semilogy(s_line, np.maximum(c[:, a], 1e-12), label=f"V, spread {sp}")
    ax.axhline(sf2[a], color="k", ls="--", lw=0.8, label="sf^2")
    ax.axhline(sn2[a], color="k", ls=":", lw=0.8, label="sn^2")
    ax.set_title(f"output {a}")
    ax.set_xlabel("distance along the line")
axes[0].legend(fontsize=7)
fig.tight_layout()
show(fig, "06_expected_variance.png", dpi=110)
assert np.all(curves[0.0] <= sf2 * (1 + 1e-9))  # never above the prior

# %% [markdown]
# **Check 2: the gradient of J with the information-gain term** against central finite
# differences, and the scales of the three terms over random policies: the paper's
# sum_t ln|Sigma_t| (nats), the normalised term (nats per state dimension and step) and the
# information gain (nats the model could learn).

# %%
obj = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=nc, H=H, alpha=1.0,
                        exploration="info-gain", backend="graph")
th0 = obj.initial_params()
_, g = obj.value_and_grad(th0)
h = 1e-6
fd = np.array([(obj.value(th0 + h * e) - obj.value(th0 - h * e)) / (2 * h)
               for e in np.eye(len(th0))])
err = float(np.linalg.norm(g - fd) / np.linalg.norm(fd))
print(f"dJ/dtheta (info-gain, alpha = 1): AD vs FD relative error {err:.1e}")
assert err < 1e-6

parts = [obj.breakdown(th0 + 0.5 * rng.standard_normal(th0.shape)) for _ in range(8)]
scale = {"sum ln|Sigma_t|": [p["logdet"].sum() for p in parts],
         "normalised": [p["logdet"].sum() / (H * CARTPOLE.n_state) for p in parts],
         "sum I_t": [p["info"].sum() for p in parts],
         "sum E[c_t]": [p["cost"] for p in parts]}
table(["term", "min", "max", "range"],
      [[k, float(min(v)), float(max(v)), float(max(v) - min(v))] for k, v in scale.items()],
      fmt="{:>18}")
info = np.array(scale["sum I_t"])
assert np.all(info >= 0) and np.all(info <= H * 0.5 * np.log1p(sf2 / sn2).sum() + 1e-9)

# %% [markdown]
# **Reading.** V matches Monte Carlo within its standard error everywhere, is small at the
# data and approaches sf^2 away from it, so I_t measures what the model does not know rather
# than how much the dynamics spread. Its range over policies is of the order of the expected
# cost's, while the paper's sum ln|Sigma_t| ranges over much more: with I_t a weight alpha
# means "nats of model information per unit of cost" on every system. Its plug-in form
# bounds the expected information from above (Jensen), tightly for small spreads. The
# learner's `--alpha auto` sets alpha from these scales at each trial
# (`aepilco_sym/learning/auto_alpha.py`).

# %%
print(f"notebook 6 done in {time.perf_counter() - t_start:.1f} s")
