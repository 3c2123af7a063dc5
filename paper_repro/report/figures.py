"""The report's figures (Figures 2 and 3 analogs) as PNG files; matplotlib is used only here."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display (aepilco_sym.runs.plots does too)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..configs import SYSTEMS  # noqa: E402
from .rows import RunRow, present_methods  # noqa: E402


def _save(fig, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path.name


def _tail_curves(ax, curves, label):
    """Runs may end early (stop_after_success): thin lines show each run in full, the bold
    mean covers only the trials every run reached."""
    n = min(len(c) for c in curves)
    line, = ax.plot(np.arange(1, n + 1), np.mean([c[:n] for c in curves], axis=0), "-o",
                    ms=3, label=label)
    for c in curves:
        ax.plot(np.arange(1, len(c) + 1), c, "-", lw=0.6, alpha=0.3, color=line.get_color())


def figures(rows: list[RunRow], results: Path) -> list[str]:
    """Write the Figure 2/3 analogs of each system into ``results``; return the file names."""
    made = []
    for system, setup in SYSTEMS.items():
        srows = [r for r in rows if r.system == system]
        if not srows:
            continue
        # Figure 2 analog: the first seed where both PILCO and AEPILCO (fixed) converged
        pil = {r.seed: r for r in srows if r.method == "pilco" and r.conv_pred}
        aep = {r.seed: r for r in srows if r.method == "aepilco-fixed" and r.conv_pred}
        both = sorted(set(pil) & set(aep))
        if both:
            s = both[0]
            fig, ax = plt.subplots(figsize=(7, 3.5))
            for r, mk, name in ((pil[s], "o", "PILCO"), (aep[s], "s", "AEPILCO")):
                t = np.arange(1, len(r.conv_real) + 1)
                ax.plot(t, r.conv_pred, f"-{mk}", ms=3, label=f"{name} predicted")
                ax.plot(t, r.conv_real, f"--{mk}", ms=3, label=f"{name} real")
            ax.set(xlabel="step", ylabel="cost", title=f"{system}: convergent trial, seed {s}")
            ax.legend(fontsize=8)
            made.append(_save(fig, results / f"fig2_{system}.png"))
        # Figure 3 analog: mean tail cost per trial over seeds; (a) the methods, (b) the
        # fixed-alpha sweep (rewarding sign) beside PILCO's alpha = 0, as the paper's figure
        sweep = [m for m in present_methods(srows) if m == "pilco" or
                 (m.startswith("aepilco-fixed") and "literal" not in m)]
        panels = [("methods", [m for m in present_methods(srows) if "@" not in m])]
        if any("@" in m for m in sweep):
            sweep.sort(key=lambda m: next(r.alpha for r in srows if r.method == m))
            panels.append(("fixed alpha", sweep))
        tails = {m: [r.tail_cost for r in srows
                     if r.method == m and r.tail_cost and r.complete]
                 for m in present_methods(srows)}
        if not any(tails.values()):  # no complete run yet: no figure rather than empty axes
            continue
        fig, axes = plt.subplots(1, len(panels), figsize=(7 * len(panels), 3.5), squeeze=False)
        for ax, (title, methods) in zip(axes[0], panels, strict=True):
            for method in methods:
                curves = tails[method]
                if not curves:
                    continue
                alpha = next(r.alpha for r in srows if r.method == method)
                label = method if title == "methods" else f"alpha = {alpha:g}"
                _tail_curves(ax, curves, f"{label} ({len(curves)})")
            ax.set(xlabel="trial", ylabel=f"mean cost, last {setup.tail_steps} steps",
                   title=f"{system}: {title}, mean over seeds", ylim=(-0.05, 1.05))
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
        made.append(_save(fig, results / f"fig3_{system}.png"))
    return made
