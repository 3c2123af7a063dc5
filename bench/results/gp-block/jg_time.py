"""J + gradient of two fixed objectives on 1 and 2 block threads, best of R calls.

    python bench/results/gp-block/jg_time.py cartpole   # N = 300 full GP, H = 40, 100 centres
    python bench/results/gp-block/jg_time.py cdp        # N = 400 (random inputs), H = 100, 200

The cart pole's GP is bench/bench_objective.py's (tests/reference/synthetic.py); the cart
double pendulum's is on random inputs, as only the sizes matter for the time. BLAS is not on
the path (the block and CasADi's VM are). With a third argument T the script then evaluates
J + gradient on T threads for 20 s, for perf record -p.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import aepilco_sym as ae
from aepilco_sym.native import set_block_threads
from aepilco_sym.problems import get_problem

ROOT = Path(__file__).resolve().parents[3]


def objective(system: str):
    rng = np.random.default_rng(0)
    if system == "cartpole":
        sys.path.insert(0, str(ROOT / "tests"))
        from aepilco_sym import gp as gp_train
        from aepilco_sym.gp import GaussianProcess

        from reference.synthetic import cartpole_gp_data
        X, Y, hyp = cartpole_gp_data(rng, 300, angle_range=4.0)
        beta, iK = gp_train.precompute_full(X, Y, hyp)
        gp = GaussianProcess(X, beta, iK, hyp)
        return ae.make_objective(get_problem("cartpole"), None, None, gp=gp, n_centres=100), 10
    p = get_problem("cart_double_pendulum")
    X = rng.standard_normal((400, p.n_gp_in))
    Y = 0.1 * rng.standard_normal((400, p.n_state))
    return ae.make_objective(p, X, Y, n_centres=p.n_centres, noisy_input=True), 3


def main() -> None:
    obj, repeat = objective(sys.argv[1])
    th = obj.initial_params()
    for nt in (1, 2):
        set_block_threads(nt)
        obj.value_and_grad(th)
        ts = []
        for _ in range(repeat):
            t = time.perf_counter()
            obj.value_and_grad(th)
            ts.append(time.perf_counter() - t)
        print(f"{sys.argv[1]}: {nt} thread(s): J + gradient {1e3 * min(ts):.1f} ms", flush=True)
    if len(sys.argv) > 2:
        set_block_threads(int(sys.argv[2]))
        t = time.perf_counter()
        while time.perf_counter() - t < 20:
            obj.value_and_grad(th)


if __name__ == "__main__":
    main()
