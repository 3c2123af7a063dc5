"""How long CasADi takes to differentiate the constraint rows (cart pole, random data).

    PYTHONPATH=TREE python bench/results/gp-block/jac_build_probe.py N jacobian|reverse

Builds the rows' Jacobian either as ``ca.jacobian(rows, theta)`` or from ``reverse(n)`` of
the rows' Function with identity seeds, and prints the seconds of the symbolic build, of the
Function and of two evaluations at the start policy. Used to find why the fused sweeps'
large G output slowed the constraint Jacobian (README, "fused sweeps on the lean reverse").
"""

from __future__ import annotations

import sys
import time

import casadi as ca
import numpy as np

import aepilco_sym as ae
from aepilco_sym.problems import get_problem


def main() -> None:
    n, mode = int(sys.argv[1]), sys.argv[2]
    p = get_problem("cartpole")
    rng = np.random.default_rng(0)
    X = rng.standard_normal((n, p.n_gp_in))
    Y = 0.1 * rng.standard_normal((n, p.n_state))
    obj = ae.make_objective(p, X, Y, constraints=p.constraint_set((("x", -0.35, 0.35),)))
    cg = obj._cons()
    t = time.perf_counter()
    if mode == "jacobian":
        ex = ca.jacobian(cg._g, cg._theta)
    else:
        F = ca.Function("rows", cg._ins, [cg._g])
        R = F.reverse(cg._g.numel())
        ex = R(*cg._ins, F(*cg._ins), ca.DM.eye(cg._g.numel()))[0]
    print(f"symbolic {mode}: {time.perf_counter() - t:.2f} s")
    t = time.perf_counter()
    f = ca.Function("f", cg._ins, [ex])
    print(f"Function: {time.perf_counter() - t:.2f} s")
    args = [ca.DM(obj.initial_params()), *obj._starts[0], *obj._con]
    for k in (1, 2):
        t = time.perf_counter()
        f(*args)
        print(f"evaluation {k}: {time.perf_counter() - t:.2f} s")


if __name__ == "__main__":
    main()
