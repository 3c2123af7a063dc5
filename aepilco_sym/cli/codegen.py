"""``aepilco codegen objective SYSTEM ...`` and ``aepilco codegen policy RUN_DIR ...``."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..codegen.objective_c import CODEGEN_BACKENDS, generate_objective
from ..codegen.policy_c import check_policy, compile_policy, write_policy
from ..problems import load_problem
from ..runs.folder import RunFolderError
from ..runs.policy import load_run_policy
from .args import int_at_least
from .run import SYSTEM_HELP


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``codegen`` (``objective`` and ``policy``) on an argparse subparsers object."""
    cg = subparsers.add_parser("codegen", help="write C code of the objective or a policy",
                               description="Write self-contained C (libc/libm only).")
    sub = cg.add_subparsers(dest="codegen_target", required=True)
    ob = sub.add_parser("objective", help="J and dJ/dtheta with data as inputs")
    ob.add_argument("system", help=SYSTEM_HELP)
    ob.add_argument("--N", type=int_at_least("--N"), required=True,
                    help="GP points (or inducing inputs)")
    ob.add_argument("--n-centres", type=int_at_least("--n-centres"), default=None)
    ob.add_argument("--horizon", type=int_at_least("--horizon"), default=None)
    ob.add_argument("--literal-sign", action="store_true",
                    help="Eq. 12's printed sign (alpha > 0 penalises entropy)")
    ob.add_argument("--noisy-input", action="store_true",
                    help="predict the policy acting on noisy observations (as `aepilco run "
                    "--noisy-input`)")
    ob.add_argument("--backend", choices=CODEGEN_BACKENDS, default="compiled",
                    help="compiled: the fused C moment-matching block (fast); graph: the "
                    "pure CasADi graph")
    ob.add_argument("--out", type=Path, default=Path("codegen"))
    ob.add_argument("--compile", action="store_true",
                    help="also build NAME.so with the system C compiler (-O1 for compiled, "
                    "-O3 for graph; the blocks at the in-process flags)")
    po = sub.add_parser("policy", help="u = pi(x) of a saved run as C")
    po.add_argument("run_dir", type=Path)
    po.add_argument("--trial", type=int_at_least("--trial"), default=None,
                    help="default: the run's latest trial that succeeded, else its last")
    po.add_argument("--name", default="aepilco_policy", help="C function name")
    po.add_argument("--out", type=Path, default=None, help="default: RUN_DIR/codegen")
    po.add_argument("--compile", action="store_true",
                    help="also build NAME.so and check it against the Python policy")
    return cg


def cmd_codegen(args, ap: argparse.ArgumentParser) -> int:
    """Run ``aepilco codegen ...``; 0 on success, 2 on bad input, 1 if compiling fails."""
    try:
        if args.codegen_target == "objective":
            return _objective(args)
        return _policy(args)
    except (ValueError, RunFolderError) as exc:
        ap.error(str(exc))
    except RuntimeError as exc:
        print(f"aepilco codegen: {exc}")
        return 1


def _objective(args) -> int:
    gen = generate_objective(load_problem(args.system), args.N, n_centres=args.n_centres,
                             H=args.horizon, literal_sign=args.literal_sign,
                             backend=args.backend, noisy_input=args.noisy_input)
    for p in gen.write(args.out):
        print(p)
    if args.compile:
        so = gen.compile(args.out / f"{gen.name}.so")
        print(f"{so} (load with casadi.external({gen.name!r}, {str(so)!r}))")
    return 0


def _policy(args) -> int:
    rp = load_run_policy(args.run_dir, args.trial)
    out = args.out if args.out is not None else Path(args.run_dir) / "codegen"
    paths = write_policy(rp.problem, rp.policy, rp.theta, out, name=args.name,
                         comment=f"   Run folder {Path(args.run_dir).resolve()}, "
                                 f"trial {rp.trial}.")
    for p in paths:
        print(p)
    if args.compile:
        so = compile_policy(paths[0])
        err = check_policy(so, args.name, rp.problem, rp.policy, rp.theta)
        print(f"{so}: largest difference to the Python policy on 300 random states, "
              f"in units of its rounding scale: {err:.2e} (limit 1e-12)")
        return 0 if err < 1e-12 else 1
    return 0
