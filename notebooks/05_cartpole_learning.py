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
# # 5. Learning the cart-pole swing-up
#
# The loop of paper Algorithm 1 through `aepilco_sym.learning.learn`: one random rollout, then
# per trial train the GP on all data, optimise the RBF policy on J (here AEPILCO with the
# paper's alpha = 0.3 for the cart pole), run it on the true plant (CVODES, observation noise
# std 0.01) and add the data. `learn` is a generator of `TrialRecord`s; it neither prints nor
# writes, so this notebook does both. Quick mode: 2 trials, few iterations, few centres (the
# policy will not swing up; the full run takes several minutes per trial).

# %%
import json
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from aepilco_sym import codegen, native
from aepilco_sym.learning import LearnerConfig, SuccessRule, learn, trials_to_success
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.runs import folder, load_run_policy
from aepilco_sym.runs.plots import plot_cost, plot_learning_curve, plot_states

from _common import QUICK, ROOT, figure_dir, show, show_png, table

t_start = time.perf_counter()
p = CARTPOLE
if QUICK:
    config = LearnerConfig(method="aepilco", trials=2, max_iter=5,
                           n_centres=5, gp_max_iter=20, seed=0)
else:
    config = LearnerConfig(method="aepilco", trials=6, max_iter=60,
                           seed=0)
print(config)

# %% [markdown]
# ## Run the loop
# Each record is saved to a run folder exactly as `aepilco run` does (config.json,
# trials.jsonl, trial_NNN.npz), so the policy can be exported to C at the end.

# %%
out = Path(tempfile.mkdtemp(prefix="aepilco_nb5_")) / "run"
folder.open_run(out, p, config)
records = []
for rec in learn(p, config):
    folder.save_trial(out, rec)
    records.append(rec)
    if rec.trial == 0:
        print(f"random rollout: real sum c = {rec.real_cost.sum():.2f}")
        continue
    print(f"trial {rec.trial}: N = {rec.n_train}, alpha = {rec.alpha}, J {rec.J0:.3f} -> "
          f"{rec.J:.3f} ({rec.opt_iters} iterations, {rec.t_opt:.1f} s), predicted sum E[c] "
          f"{rec.pred_cost.sum():.2f}, real sum c {rec.real_cost.sum():.2f}, "
          f"{'solved' if rec.success else 'not solved'}")

# %% [markdown]
# ## Live checks on the records

# %%
ctrl = [r for r in records if r.trial > 0]
assert [r.trial for r in records] == list(range(config.trials + 1))
for r in ctrl:
    assert r.n_train == sum(len(x.u) for q in records if q.trial < r.trial for x in q.rollouts)
    assert r.J <= r.J0 + 1e-12  # the optimiser returns the best point seen
    assert r.pred_cost.shape == r.real_cost.shape == (p.horizon,)
    assert np.all((r.pred_cost >= -1e-9) & (r.pred_cost <= 1 + 1e-9))  # E[c] of c in [0, 1]
    assert np.all(r.pred_cost_std >= 0) and np.all(np.isfinite(r.theta))
    assert r.alpha == config.alpha_at(r.trial, p.default_alpha) == 0.3
# the saved run folder reads back the same records
back = folder.load_trials(out)
assert [b.trial for b in back] == [r.trial for r in records]
assert np.array_equal(back[-1].theta, records[-1].theta)
first, stayed = trials_to_success(records)
table(["trial", "N", "J", "pred sum c", "real sum c", "solved"],
      [[r.trial, r.n_train, r.J, float(r.pred_cost.sum()), float(r.real_cost.sum()),
        r.success] for r in ctrl])
print(f"trials to success: {first} (stayed solved: {stayed})")

# %% [markdown]
# ## Figures: predicted vs real cost (with the +-2 std band), the states, the learning curve

# %%
fig_dir = figure_dir()
last = records[-1]
plot_cost(last, p, fig_dir / "05_cost.png")
plot_states(last, p, fig_dir / "05_states.png")
plot_learning_curve(records, p, fig_dir / "05_learning_curve.png")
for name in ("05_cost.png", "05_states.png", "05_learning_curve.png"):
    assert (fig_dir / name).stat().st_size > 0
    show_png(fig_dir / name)
print(f"figures in {fig_dir}")

# %% [markdown]
# ## A full-size run: the learned swing-up
# The run above is too short to learn (quick mode) or takes minutes per trial (full mode).
# The reproduction commits every finished run's `trials.jsonl` (paper_repro/runs/), which
# holds each trial's real cost per step, so a full run can be shown without running it: PILCO
# with the original package's budget (150 line searches, 100 centres) on seed 0. The paper's
# AEPILCO weight alpha = 0.3 solved no cart-pole seed there (REPRODUCTION.md), so this is the
# method that learns. The recorded success flags are checked against the success rule.

# %%
run_dir = ROOT / "paper_repro" / "runs" / "reference" / "cartpole" / "pilco" / "seed0"
saved = json.loads((run_dir / "config.json").read_text())["config"]
lines = [json.loads(line) for line in (run_dir / "trials.jsonl").read_text().splitlines()]
rule = SuccessRule(saved["success_threshold"], saved["success_hold"])
for rec in lines:
    assert rule(np.array(rec["real_cost"])) == rec["success"], rec["trial"]
first_ok = next(rec["trial"] for rec in lines if rec["success"])
print(f"{saved['method']}, {saved['max_iter']} line searches, {saved['n_centres']} centres: "
      f"{len(lines) - 1} trials, first solved at trial {first_ok}")

fig, ax = plt.subplots(figsize=(7.5, 3.5))
t = np.arange(1, p.horizon + 1) * p.dt
for rec in lines[:first_ok + 2]:
    style = dict(lw=2.5) if rec["trial"] == first_ok else dict(lw=1.2, alpha=0.8)
    label = "random rollout" if rec["trial"] == 0 else f"trial {rec['trial']}"
    ax.plot(t, rec["real_cost"], label=label + (" (solved)" if rec["success"] else ""), **style)
ax.axhline(rule.threshold, color="k", ls=":", lw=0.8, label="success threshold")
ax.set(xlabel="time (s)", ylabel="real cost c(x_t)", ylim=(-0.05, 1.05),
       title="cart pole, PILCO seed 0 (committed reproduction run): real cost per step")
ax.legend(fontsize=8)
fig.tight_layout()
show(fig, "05_full_run_cost.png")

# %% [markdown]
# ## The learned policy as C
# `aepilco codegen policy RUN_DIR --compile` does the same from the shell.

# %%
if native.compiler() is not None:
    rp = load_run_policy(out)  # the system, the policy object and theta the run hands over
    prob, pol, theta, k = rp.problem, rp.policy, rp.theta, rp.trial
    c_file, h_file = codegen.write_policy(prob, pol, theta, out / "codegen")
    so = codegen.compile_policy(c_file)
    assert k == last.trial and np.array_equal(theta, last.theta)
    err = codegen.check_policy(so, "aepilco_policy", prob, pol, theta)
    print(f"{c_file}: trial {k}, C vs Python policy {err:.1e} (in rounding units)")
    assert err < 1e-12
    # the C policy drives the same action as the learner's closed loop at the final state
    x = last.rollouts[-1].x_obs[-1]
    u_py = pol.evaluate(theta, p.augment(x)[list(p.policy_idx)])[0]
    u_c = codegen.CPolicy(so, "aepilco_policy", p.n_state, p.n_actions)(x)
    assert np.allclose(u_c, u_py, rtol=0, atol=1e-9)

# %%
print(f"notebook 5 done in {time.perf_counter() - t_start:.1f} s")
