"""Generated C objective vs the in-process CasADi graph, cart pole (H = 40, 100 centres).

Usage:  python bench/bench_codegen.py [--N 200 400] [--repeat R]

For each N, the objective's (J, dJ/dtheta) C code (codegen.generate_objective) is compiled
fresh (no cache) with -O1 and -O3, each with and without -ffast-math, for both variants:
``graph`` (the pure MX graph as C) and ``block`` (the fused C moment-matching block of
native/c/gp_block.c, always at the in-process block flags, plus the rest as C at the given flags).
Printed per row: generation time, compile time, best-of-R J+gradient time, and the relative
differences of J and of the gradient (2-norm) to the in-process Function the code was
generated from (the same graph, horizon as call nodes), and of the gradient to the default
in-process objective (inline horizon, compiled kernel). BLAS/OpenMP threads are limited to 1.

Chosen (codegen.DEFAULT_FLAGS): compiled -O1, graph -O3, no -ffast-math. Without -ffast-math the
C gives the in-process numbers bit for bit; with it the gradient moves by 1e-7..1e-6 relative
(the RBF weights' ill-conditioned solve amplifies reassociation), breaking the 1e-10 agreement,
for a speed-up that is not consistent. For 'block' the time is in the blocks (own flags), so
-O1 is as fast as -O3 and compiles faster; for 'graph' -O3 is ~2x faster than -O1.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # tests/reference

FLAG_SETS = (("-O1",), ("-O1", "-ffast-math"), ("-O3",), ("-O3", "-ffast-math"))


def _rel(a, b):
    import numpy as np

    a, b = np.ravel(a), np.ravel(b)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def bench_N(N: int, repeat: int, out) -> None:
    import casadi as ca
    import numpy as np
    from threadpoolctl import threadpool_limits

    import aepilco_sym as ae
    from aepilco_sym import codegen, native
    from aepilco_sym.problems import CARTPOLE

    from reference.synthetic import cartpole_gp_data
    from timing import best_time

    threadpool_limits(1)
    rng = np.random.default_rng(0)
    X, Y, hyp = cartpole_gp_data(rng, N, angle_range=4.0)
    ref = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=100, backend="auto")
    theta = ref.initial_params()
    _, g_ref = ref.value_and_grad(theta)
    data = ref.data_args()
    rows = []
    t_ref = best_time(lambda: ref.value_and_grad(theta), repeat)
    kname = "compiled" if native.compiler() else "graph"
    rows.append((f"in-process default (inline, {kname} kernel)", float("nan"), float("nan"),
                 t_ref, 0.0, 0.0, 0.0))
    for kernel in ("graph", "compiled"):
        obj = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=100,
                                backend=kernel, horizon_mode="call")
        J0, g0 = obj.value_and_grad(theta)
        t0 = best_time(lambda obj=obj: obj.value_and_grad(theta), repeat)
        rows.append((f"in-process {kernel} (call)", float("nan"), float("nan"), t0, 0.0, 0.0,
                     _rel(g0, g_ref)))
        t = time.perf_counter()
        gen = codegen.generate_objective(CARTPOLE, N, n_centres=100, backend=kernel)
        t_gen = time.perf_counter() - t
        with tempfile.TemporaryDirectory() as tmp:
            for flags in FLAG_SETS:
                so = Path(tmp) / f"{gen.name}_{'_'.join(f.strip('-') for f in flags)}.so"
                t = time.perf_counter()
                gen.compile(so, flags)
                t_cc = time.perf_counter() - t
                F = ca.external(gen.name, str(so))

                def call(F=F):
                    return F(theta, *data)

                tJ = best_time(call, repeat)
                J, g = call()
                rows.append((f"C {kernel} {' '.join(flags)}", t_gen, t_cc, tJ,
                             abs(float(J) - J0) / abs(J0), _rel(np.array(g), g0),
                             _rel(np.array(g), g_ref)))
    print(f"\ncart pole, N = {N}, H = 40, 100 centres; J+grad best of {repeat}; "
          f"rel. differences to the generating in-process Function (dJ, dg) and to the default"
          f" objective (dg_def)", file=out)
    print(f"{'variant':44} {'gen s':>6} {'cc s':>6} {'J+grad ms':>10} {'speed-up':>8} "
          f"{'dJ':>8} {'dg':>8} {'dg_def':>8}", file=out)
    for name, tg, tc, tj, dJ, dg, dgd in rows:
        print(f"{name:44} {tg:6.2f} {tc:6.1f} {1e3 * tj:10.1f} {t_ref / tj:8.2f} {dJ:8.1e} "
              f"{dg:8.1e} {dgd:8.1e}", file=out, flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, nargs="+", default=[200, 400])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    print("threads: 1 (BLAS/OpenMP); speed-up = default in-process J+grad time / row's time")
    for N in a.N:
        bench_N(N, a.repeat, sys.stdout)
    from aepilco_sym.codegen import DEFAULT_FLAGS

    print(f"\nchosen flags (codegen.DEFAULT_FLAGS): {DEFAULT_FLAGS}; see the module docstring")


if __name__ == "__main__":
    main()
