"""Report step: reads only the run folders, writes results (CSV/JSON/PNG) and REPRODUCTION.md.

    python -m paper_repro.report [--runs DIR] [--variant reference paper quick ...]
                                 [--results DIR] [--markdown FILE]

Definitions (written into REPRODUCTION.md too):
- trials to success: the first controlled trial whose real cost stays below 0.1 over its last
  10 steps (aepilco_sym.learner.SuccessRule); a run that never succeeds counts as
  budget + 1 in medians and paired tests ("> budget" when the median lands there).
- convergent trial: that first successful trial; Table 6's distance is the Euclidean norm of
  (predicted E[c_t] - real c_t) over its steps, as the paper.
- Table 8: total wall time up to and including the convergent trial, and mean per trial.
- Figure 3: mean real cost of the last 16/30/20/70 steps per trial, averaged over seeds
  (bold, over the trials every run reached) and per run (thin).
- complete run: all trials done, or (systems other than the cart pole) the 3 trials after
  the first success done (configs.SystemSetup.stop_after_success); mean time per trial is
  over the trials a run did.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from aepilco_sym.learner import LearnerConfig, trials_to_success
from aepilco_sym.runio import load_trials

from .configs import METHODS, SYSTEMS, make_config, parse_method
from .run import DEFAULT_OUT

RESULTS = Path(__file__).parent / "results"
MARKDOWN = Path(__file__).parent.parent / "REPRODUCTION.md"


@dataclass(frozen=True)
class RunRow:
    """One run folder's results; field order is runs.csv's column order (then the rest)."""

    system: str  # system name, a key of configs.SYSTEMS
    method: str  # method folder name, e.g. "aepilco-fixed" or "aepilco-fixed@0.05"
    seed: int  # the run's seed (shared across methods: comparisons are paired)
    alpha: float  # exploration weight alpha_0 from the config; 0.0 for PILCO
    alpha_decay: float | None  # omega of the decaying schedule; None for a fixed alpha
    literal_sign: bool  # Eq. 12 as printed (+ alpha sum ln|Sigma|) instead of rewarding entropy
    budget: int  # controlled trials the config allows
    trials_done: int  # last finished trial
    complete: bool  # the run is over (LearnerConfig.finished)
    stopped_early: bool  # ended before the budget (stop_after_success)
    trials_to_success: int | None  # first successful controlled trial; None if none
    stayed_solved: bool  # every trial from the first success on succeeded too
    distance: float | None  # norm of predicted - real cost at the convergent trial
    time_total: float  # wall time (s) of the controlled trials up to the convergent one
    time_per_trial: float | None  # mean wall time (s) per controlled trial; None if none
    tail_cost: tuple[float, ...]  # per controlled trial: mean real cost of its last steps
    conv_pred: tuple[float, ...] | None  # predicted E[c_t] of the convergent trial
    conv_real: tuple[float, ...] | None  # real c_t of the convergent trial
    alpha_per_trial: tuple[float, ...]  # alpha used in each controlled trial
    spread: tuple[float, ...]  # per trial: mean predicted ln|Sigma_t| (what exploration acts on)
    sum_logdet: tuple[float, ...]  # per trial: sum_t ln|Sigma_t|, one of the two sums J weighs
    sum_pred_cost: tuple[float, ...]  # per trial: sum_t E[c_t], the other one
    search_end: tuple[str, ...]  # per trial: how the policy search ended (SEARCH_ENDS)
    search_evals: tuple[int, ...]  # per trial: objective evaluations of the policy search
    search_failed: tuple[int | None, ...]  # per trial: non-finite probes; None: not recorded


def collect(root: Path) -> list[RunRow]:
    """One row per run folder under root/<system>/<method>/seed<k>."""
    rows = []
    for system in SYSTEMS:
        for method in _methods_in(root / system):
            for run in sorted((root / system / method).glob("seed*")):
                recs = load_trials(run) if (run / "trials.jsonl").exists() else []
                if not recs:
                    continue
                cfg = json.loads((run / "config.json").read_text())["config"]
                first, stayed = trials_to_success(recs)
                ctrl = [r for r in recs if r.trial > 0]
                conv = next((r for r in ctrl if r.trial == first), None)
                upto = [r for r in ctrl if first is None or r.trial <= first]
                tail = SYSTEMS[system].tail_steps
                rows.append(RunRow(
                    system=system, method=method, seed=cfg["seed"],
                    alpha=cfg["alpha"] if cfg["method"] == "aepilco" else 0.0,
                    alpha_decay=cfg["alpha_decay"], literal_sign=cfg["literal_sign"],
                    budget=cfg["trials"], trials_done=recs[-1].trial,
                    complete=LearnerConfig.from_dict(cfg).finished(recs),
                    stopped_early=recs[-1].trial < cfg["trials"],
                    trials_to_success=first, stayed_solved=stayed,
                    distance=(float(np.linalg.norm(conv.pred_cost - conv.real_cost))
                              if conv is not None else None),
                    time_total=float(sum(r.t_gp + r.t_opt + r.t_rollout for r in upto)),
                    time_per_trial=float(np.mean([r.t_gp + r.t_opt + r.t_rollout
                                                  for r in ctrl])) if ctrl else None,
                    tail_cost=tuple(float(np.mean(r.real_cost[-tail:])) for r in ctrl),
                    conv_pred=tuple(conv.pred_cost.tolist()) if conv is not None else None,
                    conv_real=tuple(conv.real_cost.tolist()) if conv is not None else None,
                    alpha_per_trial=tuple(r.alpha for r in ctrl),
                    spread=tuple(float(np.mean(r.pred_logdet)) for r in ctrl
                                 if r.pred_logdet is not None),
                    sum_logdet=tuple(float(np.sum(r.pred_logdet)) for r in ctrl
                                     if r.pred_logdet is not None),
                    sum_pred_cost=tuple(float(np.sum(r.pred_cost)) for r in ctrl),
                    search_end=tuple(search_end(r.opt_status) for r in ctrl),
                    search_evals=tuple(r.opt_evals for r in ctrl),
                    search_failed=tuple(r.opt_failed for r in ctrl),
                ))
    return rows


#: How one policy search ended, from the solver's status text (L-BFGS-B's words; IPOPT's).
SEARCH_ENDS = ("iteration limit", "converged", "line search failed", "other")


def search_end(status: str) -> str:
    """Classify an optimiser status into one of SEARCH_ENDS."""
    s = status.upper()
    if "ITERATIONS REACHED" in s or "MAXIMUM_ITERATIONS" in s:
        return "iteration limit"
    if s.startswith("CONVERGENCE") or "SOLVE_SUCCEEDED" in s or "ACCEPTABLE" in s:
        return "converged"
    if s.startswith("ABNORMAL") or "RESTORATION" in s or "ERROR_IN_STEP" in s:
        return "line search failed"
    return "other"


def _ranges(ks: list[int]) -> str:
    """[0, 1, 2, 5] -> '0-2, 5'."""
    out, i = [], 0
    while i < len(ks):
        j = i
        while j + 1 < len(ks) and ks[j + 1] == ks[j] + 1:
            j += 1
        out.append(f"{ks[i]}-{ks[j]}" if j > i else f"{ks[i]}")
        i = j + 1
    return ", ".join(out)


def _methods_in(folder: Path) -> list[str]:
    """Method folders present: METHODS order first, then the alpha sweeps by alpha."""
    if not folder.is_dir():
        return []
    found = {d.name for d in folder.iterdir() if d.is_dir()}
    sweeps = []
    for name in found - set(METHODS):
        try:
            sweeps.append((parse_method(name), name))
        except ValueError:
            continue  # not a run folder of ours
    return [m for m in METHODS if m in found] + [n for (b, a), n in sorted(sweeps)]


def _present(rows: list[RunRow]) -> list[str]:
    seen = []
    for r in rows:
        if r.method not in seen:
            seen.append(r.method)
    return seen


def _median_all(lists) -> float | None:
    """Median over every entry of every list (e.g. all trials of all runs)."""
    vals = [v for vals in lists for v in vals if math.isfinite(v)]
    return float(np.median(vals)) if vals else None


def _share_failed(counts) -> float | None:
    """Share of searches with a non-finite probe; None if any run predates the record."""
    if not counts or any(c is None for c in counts):
        return None
    return float(np.mean([c > 0 for c in counts]))


def _censored(rows):
    return np.array([r.trials_to_success if r.trials_to_success is not None
                     else r.budget + 1 for r in rows], float)


def _med_iqr(x: np.ndarray, budget: int, fmt: str = "g") -> str:
    if len(x) == 0:
        return "-"
    q1, med, q3 = np.percentile(x, [25, 50, 75])

    def f(v):
        return f"> {budget}" if v > budget else format(v, fmt)

    return f"{f(med)} [{f(q1)}, {f(q3)}]"


def tables(rows: list[RunRow]) -> dict:
    """Table 7/6/8 analogs and paired tests, per system and method."""
    from scipy.stats import wilcoxon

    out = {}
    for system, setup in SYSTEMS.items():
        srows = [r for r in rows if r.system == system]
        if not srows:
            continue
        per = {}
        for method in _present(srows):
            m = [r for r in srows if r.method == method and r.complete]
            if not m:
                continue
            budget = m[0].budget
            tts = _censored(m)
            dist = [r.distance for r in m if r.distance is not None]
            tot = [r.time_total for r in m if r.trials_to_success is not None]
            per[method] = {
                "runs": len(m), "budget": budget,
                "success_rate": float(np.mean([r.trials_to_success is not None for r in m])),
                "trials_to_success": _med_iqr(tts, budget),
                "distance": _med_iqr(np.array(dist), 10**9, ".3f") if dist else "-",
                "time_total_s": f"{np.median(tot):.0f}" if tot else "-",
                "time_per_trial_s": f"{np.median([r.time_per_trial for r in m]):.1f}",
                "seeds": sorted(r.seed for r in m),
                "spread": (float(np.median([np.mean(r.spread) for r in m if r.spread]))
                           if any(r.spread for r in m) else None),
                "alpha": float(np.median([r.alpha for r in m])),
                "sum_logdet": _median_all([r.sum_logdet for r in m]),
                "sum_pred_cost": _median_all([r.sum_pred_cost for r in m]),
                "search_end": {e: float(np.mean([x == e for r in m for x in r.search_end]))
                               for e in SEARCH_ENDS},
                "search_evals": float(np.median([x for r in m for x in r.search_evals])),
                "search_failed": _share_failed([x for r in m for x in r.search_failed]),
            }
        tests = {}
        base = {r.seed: r for r in srows if r.method == "pilco" and r.complete}
        for method in _present(srows):
            if method == "pilco":
                continue
            other = {r.seed: r for r in srows if r.method == method and r.complete}
            seeds = sorted(set(base) & set(other))
            if len(seeds) < 2:
                continue
            a = _censored([base[s] for s in seeds])
            b = _censored([other[s] for s in seeds])
            d = b - a  # method - PILCO: negative means the method needed fewer trials
            p = 1.0 if np.all(d == 0) else float(wilcoxon(a, b).pvalue)
            tests[method] = {"pairs": len(seeds), "median_method_minus_pilco": float(np.median(d)),
                             "wilcoxon_p": p}
        out[system] = {"methods": per, "paired": tests, "paper_trials": setup.paper_trials,
                       "decay_alpha_1": make_config(system, "aepilco-decay", 0).alpha_at(1),
                       "omega": setup.omega,
                       "paper_distance": setup.paper_distance, "paper_time": setup.paper_time}
    return out


def verdict(system: str, t: dict) -> list[str]:
    """Plain words per system from the paired tests, one sentence per finding."""
    words = []
    for method, r in t["paired"].items():
        diff, p = r["median_method_minus_pilco"], r["wilcoxon_p"]
        if p < 0.05:
            how = "fewer" if diff < 0 else "more" if diff > 0 else "a different number of"
            words.append(f"{method} needs {how} trials than PILCO (median paired "
                         f"difference, method - PILCO: {diff:+g} trials; Wilcoxon p = "
                         f"{p:.3g}, {r['pairs']} seeds)")
        else:
            words.append(f"{method}: no significant difference from PILCO (median paired "
                         f"difference, method - PILCO: {diff:+g} trials; p = {p:.3g}, "
                         f"{r['pairs']} seeds)")
    if t["decay_alpha_1"] < 1e-30:  # below any double's resolution next to the cost sum
        size = (f"is {t['decay_alpha_1']:.3g} at trial 1 and smaller after"
                if t["decay_alpha_1"] > 0 else "underflows to 0 from trial 1")
        words.append(f"with omega = {t['omega']:g} the decaying alpha {size}, numerically "
                     "zero: aepilco-decay is PILCO here (J and its gradient are bit-identical "
                     "to PILCO's, paper_repro/NOTES.md)")
    meth = t["methods"]
    base = meth.get("pilco", {}).get("spread")
    for reward, literal in (("aepilco-fixed", "aepilco-fixed-literal"),
                            ("aepilco-decay", "aepilco-decay-literal")):
        sr, sl = meth.get(reward, {}).get("spread"), meth.get(literal, {}).get("spread")
        if base is None or sr is None or sl is None:
            continue
        more = reward if sr - base >= sl - base else literal
        words.append(f"sign: mean predicted ln|Sigma_t| vs PILCO is {sr - base:+.2f} with "
                     f"{reward} (entropy rewarded) and {sl - base:+.2f} with {literal} "
                     f"(Eq. 12 as printed), so {more} is the reading that explores more, "
                     "as the paper's text says a larger alpha should")
    return words or ["not enough paired runs for a comparison"]


def _save(fig, path: Path) -> str:
    import matplotlib.pyplot as plt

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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
        sweep = [m for m in _present(srows) if m == "pilco" or
                 (m.startswith("aepilco-fixed") and "literal" not in m)]
        panels = [("methods", [m for m in _present(srows) if "@" not in m])]
        if any("@" in m for m in sweep):
            sweep.sort(key=lambda m: next(r.alpha for r in srows if r.method == m))
            panels.append(("fixed alpha", sweep))
        tails = {m: [r.tail_cost for r in srows
                     if r.method == m and r.tail_cost and r.complete]
                 for m in _present(srows)}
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


HEADER = ("# Reproduction of the AEPILCO paper\n\n"
          "Generated by `python -m paper_repro.report` from the run folders; it reads only "
          "results. Definitions are in `paper_repro/report.py`'s docstring, the settings and "
          "their sources in `paper_repro/configs.py`. Sign convention: `aepilco-*` rewards "
          "entropy (J = sum E[c] - alpha sum ln|Sigma|); `*-literal` is Eq. 12 as printed "
          "(+ alpha sum ln|Sigma|). Variant `paper` uses the paper's line-search budgets "
          "(12/30/20/30), `reference` the original package's 150.\n")


def markdown(t: dict, rows: list[RunRow], figs: list[str], variant: str, rel: str) -> str:
    """One variant's section of REPRODUCTION.md; ``rel`` = results folder relative to it."""
    lines = [f"## Variant `{variant}`", "",
             "### Which runs are complete", "",
             "Seeds are listed as not started where another method of the system ran them.",
             "",
             "| system | method | complete runs | unfinished runs (trials done / budget) |",
             "|---|---|---|---|"]
    for system in SYSTEMS:
        srows = [r for r in rows if r.system == system]
        if not srows:
            lines.append(f"| {system} | (all) | 0 | not started |")
        seeds = {r.seed for r in srows}
        for method in _present(srows):
            m = [r for r in srows if r.method == method]
            done = [r for r in m if r.complete]
            part = [f"seed {r.seed}: {r.trials_done}/{r.budget}" for r in m
                    if not r.complete]
            missing = _ranges(sorted(seeds - {r.seed for r in m}))
            part += [f"seeds {missing}: not started"] if missing else []
            early = sum(r.stopped_early for r in done)
            note = f" ({early} ended {SYSTEMS[system].stop_after_success} trials after " \
                   "their first success)" if early else ""
            lines.append(f"| {system} | {method} | {len(done)}{note} | "
                         f"{', '.join(part) or '-'} |")
    lines += ["", "### Table 7 analog: trials to success", "",
              "median [IQR] over seeds, failures counted as budget + 1; 'paper' is the "
              "paper's single run.", "",
              "| system | method | runs | success rate | trials to success | paper |",
              "|---|---|---|---|---|---|"]
    for system, s in t.items():
        for method, r in s["methods"].items():
            # the paper's sign is ambiguous: its numbers stand beside both readings
            paper = ("" if "@" in method
                     else s["paper_trials"].get(method.replace("-literal", ""), ""))
            lines.append(f"| {system} | {method} | {r['runs']} | {r['success_rate']:.0%} | "
                         f"{r['trials_to_success']} | {paper} |")
    lines += ["", "### Table 6 analog: distance of predicted and real cost at the convergent "
              "trial", "", "| system | method | distance median [IQR] | paper |",
              "|---|---|---|---|"]
    for system, s in t.items():
        for method, r in s["methods"].items():
            key = "pilco" if method == "pilco" else "aepilco"
            paper = "" if "@" in method else s["paper_distance"].get(key, "")
            lines.append(f"| {system} | {method} | {r['distance']} | {paper} |")
    lines += ["", "### Table 8 analog: wall time on this machine (2 cores)", "",
              "| system | method | total to success (s, median) | per trial (s, median) | "
              "paper total / per trial |", "|---|---|---|---|---|"]
    for system, s in t.items():
        for method, r in s["methods"].items():
            key = "pilco" if method == "pilco" else "aepilco"
            pt = None if "@" in method else s["paper_time"].get(key)
            paper = f"{pt[0]} / {pt[1]}" if pt else ""
            lines.append(f"| {system} | {method} | {r['time_total_s']} | "
                         f"{r['time_per_trial_s']} | {paper} |")
    lines += ["", "### Scale of the exploration term", "",
              "J = sum_t E[c_t] -/+ alpha sum_t ln det Sigma_t; medians over all controlled "
              "trials of all complete runs, H steps each. A decaying schedule lists "
              "alpha_0.", "",
              "| system | method | alpha | sum_t ln det Sigma_t | alpha x that | "
              "sum_t E[c_t] |",
              "|---|---|---|---|---|---|"]
    for system, s in t.items():
        for method, r in s["methods"].items():
            sl, sc = r["sum_logdet"], r["sum_pred_cost"]
            lines.append(f"| {system} | {method} | {r['alpha']:g} | "
                         + (f"{sl:.0f} | {r['alpha'] * sl:.1f}" if sl is not None else "- | -")
                         + (f" | {sc:.1f} |" if sc is not None else " | - |"))
    lines += ["", "### How the policy searches ended", "",
              "Share of all controlled trials of complete runs. 'line search failed' is "
              "L-BFGS-B's ABNORMAL_TERMINATION_IN_LNSRCH: no step along its direction lowered "
              "J as the gradient predicted (a rough or non-finite J; paper_repro/NOTES.md). "
              "'non-finite probe': searches with at least one evaluation where J or its "
              "gradient was not finite ('-': runs saved before that was recorded).",
              "", "| system | method | " + " | ".join(SEARCH_ENDS)
              + " | evaluations per trial (median) | non-finite probe |",
              "|---|---|" + "---|" * (len(SEARCH_ENDS) + 2)]
    for system, s in t.items():
        for method, r in s["methods"].items():
            lines.append(f"| {system} | {method} | "
                         + " | ".join(f"{r['search_end'][e]:.0%}" for e in SEARCH_ENDS)
                         + f" | {r['search_evals']:.0f} | "
                         + ("-" if r["search_failed"] is None else f"{r['search_failed']:.0%}")
                         + " |")
    lines += ["", "### Paired comparison and verdict", ""]
    for system, s in t.items():
        lines.append(f"- **{system}**")
        lines += [f"  - {w}." for w in verdict(system, s)]
    if figs:
        lines += ["", "### Figures", "",
                  "Figure 3 analogs use complete runs only. Thin lines are single runs; the bold "
                  "mean covers only the trials every run reached, since runs may end a few "
                  "trials after their first success.", ""]
        lines += [f"![{f}]({rel}/{f})" for f in figs]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m paper_repro.report")
    ap.add_argument("--runs", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--variant", nargs="+", default=["reference", "paper"],
                    help="one or more of paper, reference, quick")
    ap.add_argument("--results", type=Path, default=RESULTS)
    ap.add_argument("--markdown", type=Path, default=MARKDOWN)
    a = ap.parse_args(argv)
    sections = []
    for variant in a.variant:
        rows = collect(a.runs / variant)
        if not rows:
            print(f"no finished trials under {a.runs / variant}; skipped")
            continue
        results = a.results / variant
        sections.append(write_variant(rows, variant, results, a.markdown))
    if not sections:
        ap.error(f"no finished trials under {a.runs} for {a.variant}")
    notes = Path(__file__).parent / "NOTES.md"  # hand-written status and findings
    extra = "\n" + notes.read_text() if notes.exists() else ""
    a.markdown.write_text(HEADER + extra + "\n" + "\n".join(sections))
    print(f"{a.markdown} written ({len(sections)} variants)")
    return 0


def write_variant(rows: list[RunRow], variant: str, results: Path, md_path: Path) -> str:
    """Write one variant's CSV/JSON/PNG into ``results``; return its markdown section."""
    results.mkdir(parents=True, exist_ok=True)
    t = tables(rows)
    with open(results / "runs.csv", "w", newline="") as f:
        keys = ["system", "method", "seed", "alpha", "alpha_decay", "literal_sign", "budget",
                "trials_done", "complete", "stopped_early", "trials_to_success", "stayed_solved",
                "distance", "time_total", "time_per_trial"]
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(asdict(r) for r in rows)
    (results / "summary.json").write_text(json.dumps(
        {"variant": variant, "tables": t, "tail_cost": {
            f"{r.system}/{r.method}/seed{r.seed}": r.tail_cost for r in rows}},
        indent=1, default=lambda o: None if isinstance(o, float) and math.isnan(o) else o))
    figs = figures(rows, results)
    rel = os.path.relpath(results, Path(md_path).resolve().parent)
    return markdown(t, rows, figs, variant, rel)


if __name__ == "__main__":
    raise SystemExit(main())
