"""Where the stuck rule would fire in the committed runs (read from their trials.jsonl).

Usage (repository root):  python bench/results/stuck-rule/fires.py [--k 3] [--rtol 1e-2] [DIR ...]

A trial k fires when the K controlled trials before it all failed and each lowered J by
less than RTOL relative to its start (aepilco_sym.learning.loop.stuck; K 3, RTOL 1e-2 the
learner's default). Up to a run's first firing, a run with the rule makes the same
computations as the run without it, so a run that never fires is the run the rule would
have made. Prints every run that fires: its first success, and the trials that fire.
"""

import argparse
import json
from pathlib import Path
from types import SimpleNamespace

from aepilco_sym.learning import LearnerConfig
from aepilco_sym.learning.loop import stuck


def fires(rows: list[dict], K: int, rtol: float) -> list[int]:
    """The trials of one run's records (trial 0 included) at which the rule fires."""
    cfg = LearnerConfig(stuck_trials=K, stuck_rtol=rtol)
    recs = [SimpleNamespace(**r) for r in rows]
    return [r.trial for i, r in enumerate(recs) if i > 0 and stuck(recs[:i], cfg)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("dirs", nargs="*", type=Path, default=[Path("paper_repro/runs")])
    ap.add_argument("--k", type=int, default=3)
    ap.add_argument("--rtol", type=float, default=1e-2)
    a = ap.parse_args()
    for d in a.dirs:
        for f in sorted(d.glob("*/*/*/seed*/trials.jsonl")):
            rows = [json.loads(line) for line in f.read_text().splitlines()]
            hit = fires(rows, a.k, a.rtol)
            if hit:
                first = next((r["trial"] for r in rows[1:] if r["success"]), None)
                print(f"{f.parent.relative_to(d)}: first success {first}; fires at "
                      f"{', '.join(map(str, hit))}")


if __name__ == "__main__":
    main()
