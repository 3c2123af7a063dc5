"""IPOPT's constraint Jacobian against J + gradient, and the block calls it makes.

    python bench/results/gp-block/jac_calls_probe.py N

Cart pole, a full GP on N synthetic points, 100 centres, one track constraint (40 step rows,
risk 0.01), one block thread. Builds ConstraintGraph.derivs('step') (J, dJ, the rows and
their Jacobian by ca.jacobian) and the same with reverse mode only, checks that the two
agree, counts their calls by the Function called, and times both in turn with J + gradient.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "bench"))

import aepilco_sym as ae  # noqa: E402
from aepilco_sym import gp as gp_train  # noqa: E402
from aepilco_sym.gp import GaussianProcess  # noqa: E402
from aepilco_sym.native import set_block_threads  # noqa: E402
from aepilco_sym.problems import get_problem  # noqa: E402

from reference.synthetic import cartpole_gp_data  # noqa: E402
from timing import best_times  # noqa: E402

OP_CALL = 48  # casadi.OP_CALL


def calls(f: ca.Function) -> Counter:
    return Counter(f.instruction_MX(k).which_function().name()
                   for k in range(f.n_instructions()) if f.instruction_id(k) == OP_CALL)


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    X, Y, hyp = cartpole_gp_data(np.random.default_rng(0), n, angle_range=4.0)
    beta, iK = gp_train.precompute_full(X, Y, hyp)
    obj = ae.make_objective(get_problem("cartpole"), None, None,
                            gp=GaussianProcess(X, beta, iK, hyp), n_centres=100,
                            constraints=[("x", -0.35, 0.35)], risk=0.01)
    set_block_threads(1)
    cg = obj.functions.constraints
    t = time.perf_counter()
    f_jac = cg.derivs("step")
    print(f"build, ca.jacobian: {time.perf_counter() - t:.2f} s")
    t = time.perf_counter()
    f_rev = ca.Function("rev", cg._ins, [cg._J, ca.gradient(cg._J, cg._theta), cg._g,
                                         ca.jacobian(cg._g, cg._theta,
                                                     {"allow_forward": False})])
    print(f"build, reverse only: {time.perf_counter() - t:.2f} s")
    theta = obj.initial_params()
    args = [obj._theta(theta), *obj._starts[0], *obj._con]
    a, b = ([np.array(x) for x in f(*args)] for f in (f_jac, f_rev))
    print("the same doubles:", all(np.array_equal(x, y) for x, y in zip(a, b, strict=True)))
    for name, f in (("ca.jacobian", f_jac), ("reverse only", f_rev)):
        print(name, f.n_instructions(), "instructions;", calls(f).most_common(4))
    r = best_times({"jacobian": lambda: f_jac(*args), "reverse only": lambda: f_rev(*args),
                    "J + gradient": lambda: obj.value_and_grad(theta)}, 3)
    print(", ".join(f"{k} {1e3 * v:.1f} ms" for k, v in r.items()))


if __name__ == "__main__":
    main()
