"""Start the runs of one variant from another's, up to the switch to FITC, for variants that
differ only in settings acting on FITC (fitc_ramp): a paired comparison on the same code and
machine that costs only the trials after the switch.

    python -m paper_repro.pair_prefix FROM TO SYSTEM SEED [SEED ...]

For each seed, copies FROM's trials 0..k-1 (trials.jsonl lines and npz files), k the first
trial whose GP is trained on more than the system's n_inducing points, into a new TO folder
whose config.json is FROM's with TO's settings (make_config); `python -m paper_repro.run
--variant TO ...` then resumes it at trial k. A FROM run with no such trial is copied whole,
eval.json included: it is finished as it stands. The settings may differ only in the names
given by --may-differ (default fitc_ramp); a folder that exists is left alone.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from aepilco_sym.problems import get_problem
from aepilco_sym.runs.branch import branch_run
from aepilco_sym.runs.folder import trial_lines

from .configs import make_config
from .run import DEFAULT_OUT


def pair(root: Path, src_variant: str, dst_variant: str, system: str, seed: int,
         may_differ: set[str]) -> str:
    src = root / src_variant / system / "pilco" / f"seed{seed}"
    dst = root / dst_variant / system / "pilco" / f"seed{seed}"
    if dst.exists():
        return f"{dst} exists; left alone"
    lines = trial_lines(src)
    n_inducing = get_problem(system).n_inducing
    k = next((i for i, line in enumerate(lines) if json.loads(line)["n_train"] > n_inducing),
             len(lines))
    cfg = json.loads((src / "config.json").read_text())["config"]
    config = make_config(system, "pilco", seed, variant=dst_variant)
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
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    a = ap.parse_args(argv)
    for seed in a.seeds:
        print(pair(a.out, a.src, a.dst, a.system, seed, set(a.may_differ)))


if __name__ == "__main__":
    main()
