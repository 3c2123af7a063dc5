"""GP training across the switch to FITC, chained as the learner refits: LearnerConfig's
fixed FITC budget against its ramp (fitc_ramp).

Usage (repository root):
    python bench/results/gp-training/switch_ramp.py SYSTEM STEP N0 N1 [THREADS]

Random-rollout data of SYSTEM (bench/rollout_data.py, seed 0) and 600 held-out transitions
from other rollouts. Each rule fits N = N0, N0 + STEP, ..., N1 points in turn, every fit
warm-started from the one before (hyperparameters, and inducing inputs once sparse), with
the cap LearnerConfig.gp_settings gives; the first sparse fit starts, as the learner's, from
the full GP's hyperparameters and a random subset of the points as inducing inputs. Prints
per fit: the model, its cap, objective evaluations, wall seconds and the held-out mean log
predictive density over the outputs (latent variance plus noise; higher is better). One
BLAS thread; THREADS training threads (default 1; the learner's default is every core).
"""

import os
import sys
import time
from pathlib import Path

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # bench/: rollout_data

import numpy as np  # noqa: E402
from rollout_data import held_out_log_density, random_data  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from aepilco_sym.gp.model import fit_gp  # noqa: E402
from aepilco_sym.learning import LearnerConfig  # noqa: E402
from aepilco_sym.native import set_block_threads  # noqa: E402
from aepilco_sym.problems import get_problem  # noqa: E402


def log_density(gp, X, Y) -> float:
    return float(held_out_log_density(gp, X, Y).mean())


def main(system: str, step: int, n0: int, n1: int, threads: int = 1) -> None:
    threadpool_limits(1)
    set_block_threads(threads)
    p = get_problem(system)
    rng = np.random.default_rng(0)
    X, Y = random_data(p, n1, rng)
    Xt, Yt = random_data(p, 600, rng)
    print(f"{system}: FITC M = {p.n_inducing}, warm chain N = {n0}..{n1} step {step}, "
          f"{threads} training thread(s)")
    for rule in ("fixed", "ramp"):
        cfg = LearnerConfig(fitc_ramp=rule == "ramp")
        hyp = Xu = None
        for k, n in enumerate(range(n0, n1 + 1, step)):
            s = cfg.gp_settings(n, p.n_inducing)
            t = time.perf_counter()
            gp = fit_gp(X[:n], Y[:n], seed=k, hyp0=hyp, n_inducing=p.n_inducing, settings=s,
                        Xu0=Xu if n > p.n_inducing else None)
            sec = time.perf_counter() - t
            hyp, Xu = gp.hyp, (gp.X if gp.sparse else None)
            print(f"{rule:>5} N = {n:5d} {'FITC' if gp.sparse else 'full'} cap {s.max_iter:3d} "
                  f"evals {gp.train_evals:4d} {sec:6.2f} s  held-out {log_density(gp, Xt, Yt):.3f}",
                  flush=True)


if __name__ == "__main__":
    main(sys.argv[1], *map(int, sys.argv[2:6]))
