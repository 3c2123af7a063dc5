"""Figures of a run (PNG): predicted vs real cost, state trajectories, learning curve, and for
a constrained run the constrained states against their bounds.

Figure functions only read records; they never change them. The rollout animation needs the
problem's ``draw``; every other figure works for any problem.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402

from ..learning.records import TrialRecord  # noqa: E402
from ..problems.base import Problem  # noqa: E402


def plot_cost(rec: TrialRecord, problem: Problem, path: Path) -> None:
    """Predicted E[c_t] with a +-2 std band against the real per-step cost of one trial."""
    t = np.arange(1, len(rec.real_cost) + 1) * problem.dt
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.fill_between(t, rec.pred_cost - 2 * rec.pred_cost_std,
                    rec.pred_cost + 2 * rec.pred_cost_std, alpha=0.25, label="predicted +-2 std")
    ax.plot(t, rec.pred_cost, "-o", ms=3, label="predicted E[c]")
    ax.plot(t, rec.real_cost, "-*", ms=5, label="real c (true state)")
    ax.set(xlabel="time (s)", ylabel="cost", ylim=(-0.05, 1.05),
           title=f"{problem.name}, trial {rec.trial}" + (" (solved)" if rec.success else ""))
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_predicted_cost(pred_cost: np.ndarray, pred_cost_std: np.ndarray, problem: Problem,
                        path: Path, title: str) -> None:
    """Predicted E[c_t] (H,) with a +-2 std band (std (H,)), t = 1..H: a policy's cost as
    the dynamics model foresees it (no real rollout to compare with)."""
    t = np.arange(1, len(pred_cost) + 1) * problem.dt
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.fill_between(t, pred_cost - 2 * pred_cost_std, pred_cost + 2 * pred_cost_std,
                    alpha=0.25, label="predicted +-2 std")
    ax.plot(t, pred_cost, "-o", ms=3, label="predicted E[c]")
    ax.set(xlabel="time (s)", ylabel="cost", ylim=(-0.05, 1.05), title=title)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_constraints(rec: TrialRecord, problem: Problem, constraints, z: float,
                     path: Path) -> None:
    """Per constraint (problems.ConstraintSet): the predicted mean of the constrained s_t with
    its mean +- z std band (what the search kept inside the bounds), the bounds, and s_t of
    the trial's (last) real rollout with every step outside them marked."""
    ncon = constraints.n
    t = np.arange(1, rec.pred_con_mean.shape[1] + 1) * problem.dt
    fig, axes = plt.subplots(ncon, 1, figsize=(7, 3.2 * ncon), sharex=True, squeeze=False)
    real = constraints.values(problem.augment(rec.rollouts[-1].x_true[1:])) if rec.rollouts \
        else None  # (H, ncon); a summary-only record has no rollout
    for j, ax in enumerate(axes[:, 0]):
        mu, sd = rec.pred_con_mean[j], rec.pred_con_std[j]
        ax.fill_between(t, mu - z * sd, mu + z * sd, alpha=0.25,
                        label=f"predicted mean +- {z:.2f} std")
        ax.plot(t, mu, "-o", ms=3, label="predicted mean")
        for b in (constraints.lo[j], constraints.hi[j]):
            ax.axhline(b, color="k", ls="--", lw=1)
        if real is not None:
            s = real[:, j]
            out = (s < constraints.lo[j]) | (s > constraints.hi[j])
            ax.plot(t, s, "-*", ms=4, label="real (true state)")
            ax.plot(t[out], s[out], "rx", ms=9, mew=2, label=f"outside ({int(out.sum())})")
        ax.set_ylabel(constraints.labels[j])
        ax.set_title(f"{problem.name}, trial {rec.trial}: {constraints.labels[j]} in "
                     f"[{constraints.lo[j]:g}, {constraints.hi[j]:g}], smallest predicted "
                     f"margin {np.min(rec.pred_margin[j]):+.3g}", fontsize=9)
        ax.legend(loc="best", fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_states(rec: TrialRecord, problem: Problem, path: Path) -> None:
    """True and observed state trajectories of the trial's (last) rollout."""
    r = rec.rollouts[-1]
    t = np.arange(len(r.x_true)) * problem.dt
    n = problem.n_state
    fig, axes = plt.subplots(n + 1, 1, figsize=(7, 1.6 * (n + 1)), sharex=True)
    for i, ax in enumerate(axes[:n]):
        ax.plot(t, r.x_true[:, i], label="true")
        ax.plot(t, r.x_obs[:, i], ".", ms=3, label="observed")
        ax.set_ylabel(problem.state_names[i])
    for j in range(problem.n_actions):
        axes[n].step(t[:-1], r.u[:, j], where="post", label=problem.action_names[j])
    axes[n].set(ylabel="action", xlabel="time (s)")
    axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title(f"{problem.name}, trial {rec.trial}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_learning_curve(records: Sequence[TrialRecord], problem: Problem, path: Path) -> None:
    """Per trial: summed real cost and predicted cost, solved trials marked."""
    ctrl = [r for r in records if r.trial > 0]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    if ctrl:
        k = [r.trial for r in ctrl]
        ax.plot(k, [r.real_cost.sum() for r in ctrl], "-*", label="real sum c")
        ax.plot(k, [r.pred_cost.sum() for r in ctrl], "-o", ms=3, label="predicted sum E[c]")
        solved = [r for r in ctrl if r.success]
        ax.plot([r.trial for r in solved], [r.real_cost.sum() for r in solved], "g^", ms=9,
                label="success")
    ax.set(xlabel="trial", ylabel=f"cost over {problem.horizon} steps",
           title=f"{problem.name}: learning curve")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_evaluation(ev, problem: Problem, path: Path) -> None:
    """Real cost per step of every evaluation rollout (runs/evaluate.py): solved ones green,
    the others red; the success rate in the title."""
    t = np.arange(1, ev.real_cost.shape[1] + 1) * problem.dt
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for c, ok in zip(ev.real_cost, ev.success, strict=True):
        ax.plot(t, c, color="tab:green" if ok else "tab:red", alpha=0.35, lw=1)
    ax.set(xlabel="time (s)", ylabel="real cost", ylim=(-0.05, 1.05),
           title=f"{problem.name}, policy of trial {ev.trial}: solved from "
                 f"{int(np.sum(ev.success))} of {ev.n_starts} start states "
                 f"({100 * ev.success_rate:.0f}%)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def animate_rollout(rec: TrialRecord, problem: Problem, path: Path) -> None:
    """GIF of the trial's (last) rollout on the true plant, real cost in the title; needs
    ``problem.draw`` (points (k, 2) of the mechanism at a state)."""
    if problem.draw is None:
        raise ValueError(f"problem {problem.name!r} has no draw function to animate")
    r = rec.rollouts[-1]
    pts = np.array([np.asarray(problem.draw(x), float) for x in r.x_true])  # (T, k, 2)
    if pts.ndim != 3 or pts.shape[2] != 2:
        raise ValueError(f"problem {problem.name!r}: draw(x) must return points (k, 2), got "
                         f"shape {pts.shape[1:]}")
    reach = float(np.abs(pts[..., 1]).max()) + 0.2
    xmin, xmax = min(pts[..., 0].min(), -reach) - 0.2, max(pts[..., 0].max(), reach) + 0.2
    # equal scales by the figure's shape, not by moving fixed limits (which warns)
    width = 5.0
    height = min(8.0, max(1.5, width * 2 * reach / (xmax - xmin)))
    fig, ax = plt.subplots(figsize=(width, height))
    ax.set(xlim=(xmin, xmax), ylim=(-reach, reach))
    ax.set_aspect("equal", adjustable="box")
    ax.axhline(0, color="0.8", lw=1)
    (line,) = ax.plot([], [], "-o", lw=3, ms=6)
    title = ax.set_title("")

    def frame(i):
        line.set_data(pts[i, :, 0], pts[i, :, 1])
        title.set_text(f"{problem.name} trial {rec.trial}  t={i * problem.dt:.2f}s  "
                       f"c={r.cost[i]:.2f}")
        return line, title

    anim = FuncAnimation(fig, frame, frames=len(pts), blit=False)
    anim.save(path, writer=PillowWriter(fps=max(1, round(1 / problem.dt))))
    plt.close(fig)
