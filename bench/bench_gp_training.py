"""GP training time and quality: the fixed iteration budget against the progress rule.

Usage:  python bench/bench_gp_training.py [--system pendubot] [--n 2400] [--add 60]
                                          [--rules 10:1e-4 5:1e-3] [--threads 1 2]

Data: random rollouts of the system (actions uniform in [-u_max, u_max], drawn every step,
as the learner's first trial), n transitions to train on, ``add`` more for the warm refit and
600 held-out transitions from other rollouts. For each training rule it prints the wall time,
L-BFGS-B iterations and the held-out mean log predictive density per output (latent variance
plus the noise variance; higher is better) of

  cold   a fit from nothing (FITC beyond the system's inducing-input count), and
  warm   the learner's case: n + add points, started from the hyperparameters and inducing
         inputs of the fixed rule's cold fit (the previous trial's fit), for every rule.

The first rule is always "fixed" (GPTrainSettings' max_iter = the learner's fitc_max_iter or
gp_max_iter, no progress rule): today's training. Training runs its outputs on
$AEPILCO_THREADS threads with BLAS on one (gp/outputs.py); every rule is timed with each of
--threads in turn, in one run, and the fits are checked to be identical across them.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ap = argparse.ArgumentParser()
ap.add_argument("--system", default="pendubot")
ap.add_argument("--n", type=int, default=2400)
ap.add_argument("--add", type=int, default=60)
ap.add_argument("--rules", nargs="*", default=["10:1e-4", "5:1e-3"],
                help="progress rules WINDOW:RTOL (GPTrainSettings.stop_window/stop_rtol)")
ap.add_argument("--threads", type=int, nargs="+", default=[1])
ap.add_argument("--seed", type=int, default=0)
args = ap.parse_args()
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"
sys.path.insert(0, str(Path(__file__).resolve().parent))  # rollout_data

import numpy as np  # noqa: E402
from rollout_data import held_out_log_density, random_data  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from aepilco_sym.gp import GPTrainSettings  # noqa: E402
from aepilco_sym.gp.model import fit_gp  # noqa: E402
from aepilco_sym.learning import LearnerConfig  # noqa: E402
from aepilco_sym.native import set_block_threads  # noqa: E402
from aepilco_sym.problems import get_problem  # noqa: E402


def main() -> int:
    threadpool_limits(1)
    p = get_problem(args.system)
    rng = np.random.default_rng(args.seed)
    X, Y = random_data(p, args.n + args.add, rng)
    Xt, Yt = random_data(p, 600, rng)
    cfg = LearnerConfig()

    def settings(n: int, rule) -> GPTrainSettings:  # the learner's budget for that model
        cap = cfg.fitc_max_iter if n > p.n_inducing else cfg.gp_max_iter
        if rule is None:
            return GPTrainSettings(max_iter=cap)
        return GPTrainSettings(max_iter=cap, stop_window=int(rule[0]), stop_rtol=float(rule[1]))

    sparse = args.n > p.n_inducing
    rules = [("fixed", None)] + [(r, tuple(r.split(":"))) for r in args.rules]
    model = f"FITC M = {p.n_inducing}" if sparse else "full GP"
    warm_model = "FITC" if args.n + args.add > p.n_inducing else "full GP"
    print(f"{args.system}: n = {args.n} ({model}; warm: {args.n + args.add}, {warm_model}), "
          f"caps {cfg.gp_max_iter} (full) / {cfg.fitc_max_iter} (FITC) iterations, "
          f"training threads {args.threads} (BLAS 1), 600 held-out points")
    print(f"{'rule':>9} {'fit':>5} {'threads':>7} {'seconds':>8} {'evals':>6} {'speed-up':>8}"
          "   held-out log density per output")
    base = None  # the fixed rule's cold fit: every warm refit starts from it (paired)
    for name, rule in rules:
        first: dict = {}  # fit -> (gp, seconds) on the first thread count
        for threads in args.threads:
            set_block_threads(threads)
            t = time.perf_counter()
            cold = fit_gp(X[:args.n], Y[:args.n], seed=args.seed, n_inducing=p.n_inducing,
                          settings=settings(args.n, rule))
            t_cold = time.perf_counter() - t
            base = cold if base is None else base
            t = time.perf_counter()
            warm = fit_gp(X, Y, seed=args.seed + 1, hyp0=base.hyp, n_inducing=p.n_inducing,
                          settings=settings(args.n + args.add, rule),
                          Xu0=base.X if base.sparse else None)
            t_warm = time.perf_counter() - t
            for what, gp, sec in (("cold", cold, t_cold), ("warm", warm, t_warm)):
                ref, ref_s = first.setdefault(what, (gp, sec))
                if not (np.array_equal(gp.hyp, ref.hyp) and np.array_equal(gp.X, ref.X)):
                    print(f"{name} {what}: the fit on {threads} threads differs from the fit "
                          f"on {args.threads[0]}", file=sys.stderr)
                    return 1
                ld = held_out_log_density(gp, Xt, Yt)
                print(f"{name:>9} {what:>5} {threads:7d} {sec:8.1f} {gp.train_evals:6d} "
                      f"{ref_s / sec:7.2f}x   " + " ".join(f"{v:8.3f}" for v in ld)
                      + f"   mean {ld.mean():.3f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
