"""Does the start mixture make a learned policy work from more start states? Paired replays.

For each run folder: replay its last (or --trial) policy search once more with the start
distribution split into 2 D0 + 1 Gaussians (objective/start_mixture.py, share --lam), from
the same start policy, data, GP and budget, and run both policies (the recorded one and the
mixture's) from the same --starts start states on the true plant (aepilco eval's draws).

    python bench/bench_start_mixture.py \
        paper_repro/runs/reference-gpramp/cartpole/pilco/seed{0..9} \
        --lam 0.5 --out bench/results/start-mixture/cartpole-final.jsonl

A constrained run's search keeps its chance constraints, then on every component
(objective/start_mixture.py); ``--form`` sets IPOPT's rows for the replay ('smooth' keeps K
components' Jacobian at about K gradients; --lam 0 with --form replays the single Gaussian in
that form, the control), and both policies' starts leaving the constraints are counted:

    python bench/bench_start_mixture.py bench/results/constraints-0.35-risk0.01/ipopt-seed0 \
        --lam 0.5 --form smooth --out bench/results/constraints-mixture/final.jsonl

Each finished run appends one JSON line to --out (so an interrupted sweep keeps what it has,
and a rerun skips the runs already there).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

from aepilco_sym.runs.evaluate import evaluate_policy
from aepilco_sym.runs.folder import RunFolderError, load_trials
from aepilco_sym.runs.replay import replay_trial


def compare(run: Path, trial: int | None, lam: float, starts: int, refine: int | None = None,
            form: str | None = None) -> dict:
    """The recorded search's policy against the mixture search's, on ``starts`` starts.

    ``refine``: instead of repeating the search, continue from the recorded search's result
    for at most this many line searches on the mixture (the plain search, then a short
    mixture one)."""
    recs = load_trials(run, arrays=False)
    k = recs[-1].trial if trial is None else trial
    tr = replay_trial(run, k)
    obj = tr.objective
    mix = replace(obj, start_mixture=lam, constraint_form=form or obj.constraint_form)
    t = time.perf_counter()
    if refine is None:
        res = replace(tr, objective=mix).search()  # the run's search, budget and stall rule
    else:
        res = replace(tr, objective=mix, start=tr.record.theta).search(max_iter=refine)
    t_search = time.perf_counter() - t
    rule = tr.config.success_rule()  # the run folder's own config
    ev = {name: evaluate_policy(obj.problem, obj.policy, theta, rule, n_starts=starts, seed=0,
                                trial=k, constraints=obj.constraints)
          for name, theta in (("recorded", tr.record.theta), ("mixture", res.theta))}
    out = {}
    if obj.constraints is not None:
        out = {"constraint_form": mix.constraint_form, "feasible": res.feasible,
               "min_margin": res.min_margin,
               "outside_recorded": ev["recorded"].n_outside,
               "outside_mixture": ev["mixture"].n_outside}
    return {"run": str(run), "trial": k, "lam": lam, "refine": refine, "form": form,
            "starts": starts,
            "success_recorded": ev["recorded"].success_rate,
            "success_mixture": ev["mixture"].success_rate, **out,
            "J_recorded": tr.record.J, "J_single_at_mixture_policy": obj.value(res.theta),
            "J_mixture": res.J, "J_mixture_at_recorded_policy": mix.value(tr.record.theta),
            "evals": res.n_eval, "status": res.status, "search_s": round(t_search, 1),
            "recorded_search_s": round(tr.record.t_opt, 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--trial", type=int, default=None, help="default: each run's last")
    ap.add_argument("--lam", type=float, default=0.5, help="0: no mixture (with --form)")
    ap.add_argument("--form", choices=("step", "smooth", "cdf"), default=None,
                    help="a constrained run's IPOPT rows in the replay (default: the run's)")
    ap.add_argument("--starts", type=int, default=100)
    ap.add_argument("--refine", type=int, default=None, metavar="N",
                    help="continue from the recorded policy for N line searches instead of "
                         "repeating the search")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    done = set()
    if a.out.exists():
        done = {(r["run"], r["lam"], r.get("refine"), r.get("form"))
                for r in map(json.loads, a.out.read_text().splitlines())}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    for run in a.runs:
        if (str(run), a.lam, a.refine, a.form) in done:
            continue
        try:
            row = compare(run, a.trial, a.lam, a.starts, a.refine, a.form)
        except RunFolderError as exc:  # e.g. a run committed without its .npz files
            print(f"skipped: {exc}", flush=True)
            continue
        print(json.dumps(row), flush=True)
        with a.out.open("a") as f:
            f.write(json.dumps(row) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
