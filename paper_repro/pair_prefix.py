"""Start the runs of one variant from another's, up to the trial where their settings first
act differently: a paired comparison on the same code and machine that costs only the
trials after it.

    python -m paper_repro.pair_prefix FROM TO SYSTEM SEED [SEED ...] [--at fitc|stuck]

For each seed, copies FROM's trials 0..k-1 (trials.jsonl lines and npz files) into a new TO
folder whose config.json is FROM's with TO's settings (make_config); `python -m
paper_repro.run --variant TO ...` then resumes it at trial k. k is, with ``--at fitc`` (the
default, for settings acting on FITC such as fitc_ramp), the first trial whose GP is
trained on more than the system's n_inducing points; with ``--at stuck`` (for settings
acting on stuck runs such as stuck_explore), the first trial at which the run is stuck
(learning.loop.stuck, by TO's stuck rule). A FROM run with no such trial is copied whole,
eval.json included: it is finished as it stands. The settings may differ only in the names
given by --may-differ (default fitc_ramp); a folder that exists is left alone.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from types import SimpleNamespace

from aepilco_sym.learning import LearnerConfig
from aepilco_sym.learning.loop import stuck
from aepilco_sym.problems import get_problem
from aepilco_sym.runs.branch import branch_run
from aepilco_sym.runs.folder import trial_lines

from .configs import make_config
from .run import DEFAULT_OUT

#: where a branch starts (--at)
BRANCH_AT = ("fitc", "stuck")


def branch_trial(records: list[dict], system: str, config, at: str) -> int:
    """The first trial whose computations ``config`` may change (``at``: BRANCH_AT), or
    len(records) if none does. ``records``: the source run's trials.jsonl rows."""
    if at == "fitc":
        n_inducing = get_problem(system).n_inducing
        return next((i for i, r in enumerate(records) if r["n_train"] > n_inducing),
                    len(records))
    if at == "stuck":
        rows = [SimpleNamespace(**r) for r in records]
        return next((k for k in range(1, len(rows)) if stuck(rows[:k], config)), len(rows))
    raise ValueError(f"--at must be one of {BRANCH_AT}, got {at!r}")


def pair(root: Path, src_variant: str, dst_variant: str, system: str, seed: int,
         may_differ: set[str], at: str = "fitc") -> str:
    src = root / src_variant / system / "pilco" / f"seed{seed}"
    dst = root / dst_variant / system / "pilco" / f"seed{seed}"
    if dst.exists():
        return f"{dst} exists; left alone"
    lines = trial_lines(src)
    # the source's settings as the learner reads them (fields added since it was written
    # take the values ABSENT gives them, which is what the run computed with)
    saved = LearnerConfig.from_dict(json.loads((src / "config.json").read_text())["config"])
    cfg = json.loads(json.dumps(saved.to_dict()))
    config = make_config(system, "pilco", seed, variant=dst_variant)
    k = branch_trial([json.loads(line) for line in lines], system, config, at)
    new = json.loads(json.dumps(config.to_dict()))
    differ = {name for name in new if new[name] != cfg.get(name)}
    if not differ <= may_differ:
        raise SystemExit(f"{src_variant} and {dst_variant} differ in {sorted(differ)}, "
                         f"not only in {sorted(may_differ)}")
    k = branch_run(src, dst, k, config)
    return f"{dst}: {k} of {len(lines)} trials taken"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("system")
    ap.add_argument("seeds", type=int, nargs="+")
    ap.add_argument("--may-differ", nargs="+", default=["fitc_ramp"])
    ap.add_argument("--at", choices=BRANCH_AT, default="fitc")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    a = ap.parse_args(argv)
    for seed in a.seeds:
        print(pair(a.out, a.src, a.dst, a.system, seed, set(a.may_differ), a.at))


if __name__ == "__main__":
    main()
