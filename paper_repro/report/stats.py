"""Statistics of the rows: medians, IQR, censoring, the paired Wilcoxon test; the verdict."""

from __future__ import annotations

import math

import numpy as np

from aepilco_sym.problems import PROBLEMS

from ..configs import SYSTEMS, make_config
from .rows import SEARCH_ENDS, RunRow, present_methods


def _median_all(lists) -> float | None:
    """Median over every entry of every list (e.g. all trials of all runs)."""
    vals = [v for vals in lists for v in vals if math.isfinite(v)]
    return float(np.median(vals)) if vals else None


def _median_of(xs) -> str:
    """'12.3' (the median of the recorded values, one per run), '-' if none recorded them;
    runs without one are left out, and so named by the count: '12.3 (4 runs)'."""
    vals = [x for x in xs if x is not None]
    if not vals:
        return "-"
    text = f"{np.median(vals):.1f}"
    return text if len(vals) == len(xs) else f"{text} ({len(vals)} runs)"


def _share_failed(counts) -> float | None:
    """Share of searches with a non-finite probe; None if any run predates the record."""
    if not counts or any(c is None for c in counts):
        return None
    return float(np.mean([c > 0 for c in counts]))


def _censored(rows):
    return np.array([r.trials_to_success if r.trials_to_success is not None
                     else r.budget + 1 for r in rows], float)


def paired_trials(first, second) -> tuple[np.ndarray, np.ndarray, float]:
    """Trials to success of two lists of runs paired by position (failures counted as the
    budget + 1) and the paired Wilcoxon p (1 when every pair ties)."""
    from scipy.stats import wilcoxon  # here, not at the top: scipy.stats is slow to import

    a, b = _censored(first), _censored(second)
    return a, b, 1.0 if np.all(a == b) else float(wilcoxon(a, b).pvalue)


def _med_iqr(x: np.ndarray, budget: int, fmt: str = "g") -> str:
    if len(x) == 0:
        return "-"
    q1, med, q3 = np.percentile(x, [25, 50, 75])

    def f(v):
        return f"> {budget}" if v > budget else format(v, fmt)

    return f"{f(med)} [{f(q1)}, {f(q3)}]"


def _share(xs: list[float]) -> str:
    """'97% [95%, 99%] (n runs)' of evaluation shares, or '-' when none were evaluated."""
    if not xs:
        return "-"
    q = np.percentile(xs, [50, 25, 75])
    return f"{q[0]:.0%} [{q[1]:.0%}, {q[2]:.0%}] ({len(xs)} runs)"


def tables(rows: list[RunRow]) -> dict:
    """Table 7/6/8 analogs and paired tests, per system and method."""
    out = {}
    for system, setup in SYSTEMS.items():
        srows = [r for r in rows if r.system == system]
        if not srows:
            continue
        per = {}
        for method in present_methods(srows):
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
                "cpu_per_trial_s": _median_of([r.cpu_per_trial for r in m]),
                "final_eval": _share([r.final_eval for r in m if r.final_eval is not None]),
                "seeds": sorted(r.seed for r in m),
                "spread": (float(np.median([np.mean(r.spread) for r in m if r.spread]))
                           if any(r.spread for r in m) else None),
                "alpha": float(np.median([r.alpha for r in m])),
                "sum_logdet": _median_all([r.sum_logdet for r in m]),
                "exploration": m[0].exploration,
                "sum_info": _median_all([r.sum_info for r in m]),
                "explore": _median_all([r.explore for r in m]),
                "sum_pred_cost": _median_all([r.sum_pred_cost for r in m]),
                "search_end": {e: float(np.mean([x == e for r in m for x in r.search_end]))
                               for e in SEARCH_ENDS},
                "search_evals": float(np.median([x for r in m for x in r.search_evals])),
                "search_failed": _share_failed([x for r in m for x in r.search_failed]),
            }
        tests = {}
        base = {r.seed: r for r in srows if r.method == "pilco" and r.complete}
        for method in present_methods(srows):
            if method == "pilco":
                continue
            other = {r.seed: r for r in srows if r.method == method and r.complete}
            seeds = sorted(set(base) & set(other))
            if len(seeds) < 2:
                continue
            a, b, p = paired_trials([base[s] for s in seeds], [other[s] for s in seeds])
            d = b - a  # method - PILCO: negative means the method needed fewer trials
            tests[method] = {"pairs": len(seeds), "median_method_minus_pilco": float(np.median(d)),
                             "wilcoxon_p": p}
        out[system] = {"methods": per, "paired": tests, "paper_trials": setup.paper_trials,
                       "decay_alpha_1": make_config(system, "aepilco-decay", 0).alpha_at(
                           1, PROBLEMS[system].default_alpha),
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
