"""Code generation: the objective with its gradient, and a learned policy u = pi(x), as C.

Objective.  ``generate_objective`` writes C for ``(theta, m0, S0, X, beta, iK, hyp, Cc, z,
alpha) -> (J, dJ/dtheta)`` (objective.INPUT_NAMES; CasADi's dense column-major layout, see the
.json written next to it). The graph is built with the horizon as call nodes
(``horizon_mode="call"``): one step Function and its adjoint are generated once instead of H
inlined copies (40x less C; inlined code at N = 50 took ~10 min to compile). Two variants:

* ``kernel="block"`` (default): the N-sized moment-matching work is ckernel/kernel_block's fused
  C block with its exact adjoint. CasADi emits calls to it; its source is written into the same
  output (one translation unit per block, symbols prefixed with the objective's name), so the
  result is still self-contained C. The blocks are compiled with ckernel.DEFAULT_FLAGS (exactly
  as in-process), the rest with ``flags``.
* ``kernel="graph"``: the pure MX graph (qkernel.py); one C file.

Both need nothing but libc and libm (the block's vectorised exp comes from glibc's libmvec,
which -lm links on x86-64 glibc). ``CompiledObjective`` compiles once per shape into
``ckernel.cache_dir()`` (file name = shapes + hash of sources, flags, compiler, CPU), loads the
library with ``casadi.external`` and offers api.Objective's ``value_and_grad`` /
``n_params`` / ``initial_params``; anything else (``breakdown``, ``policy``, ``functions`` for
IPOPT) is the wrapped in-process objective's.

Policy: policy_codegen.py (``generate_policy``, ``CPolicy``; re-exported here).

Command line: ``aepilco codegen objective SYSTEM --N 200 ...`` and
``aepilco codegen policy RUN_DIR ...`` (``add_parser`` / ``run``; also
``python -m aepilco_sym.codegen ...``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from . import ckernel
from .kernel_block import block_source
from .objective import INPUT_NAMES, build_objective
from .policy import RBFPolicy
from .policy_codegen import (  # noqa: F401  (re-exported: one codegen namespace)
    POLICY_FLAGS,
    CPolicy,
    check_policy,
    compile_c,
    generate_policy,
    load_run_policy,
    policy_rounding_scale,
    policy_source,
    python_policy,
    rbf_weights,
)
from .problems import PROBLEMS, Problem, get_problem
from .qkernel import qkernel_graph
from .validate import as_array

#: Flags for the generated objective (not the blocks), per variant; bench/bench_codegen.py.
#: Both give the in-process numbers bit for bit. -ffast-math does not (1e-7..1e-6 relative
#: gradient changes: the RBF weights' ill-conditioned solve amplifies its reassociation) and
#: is not reliably faster. 'block': -O1 runs as fast as -O3 (the time is in the blocks, which
#: have their own flags) and compiles 1.5-3x faster; 'graph': -O3 is ~2x faster than -O1.
DEFAULT_FLAGS = {"block": ("-O1",), "graph": ("-O3",)}
#: Flags for the fused blocks: ckernel's, so the numbers equal the in-process compiled kernel.
BLOCK_FLAGS = tuple(f for f in ckernel.DEFAULT_FLAGS if f not in ("-shared", "-fPIC"))
CODEGEN_KERNELS = ("block", "graph")


# ---------------------------------------------------------------------------- objective
@dataclass(frozen=True)
class GeneratedObjective:
    """C sources of one objective: ``files`` maps file name -> (text, compile flags or None
    for a header); ``name`` is the exported function; ``layout`` describes its arguments."""

    name: str
    files: dict
    layout: dict

    def digest(self, flags: tuple[str, ...], cc: str) -> str:
        h = hashlib.sha1()
        for fname in sorted(self.files):
            text, fl = self.files[fname]
            h.update(fname.encode() + text.encode() + repr(fl).encode())
        h.update(repr(tuple(flags)).encode() + cc.encode() + ckernel._cpu_tag().encode())
        return h.hexdigest()[:12]

    def write(self, out_dir: Path) -> list[Path]:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        paths = []
        for fname, (text, _fl) in self.files.items():
            (out_dir / fname).write_text(text)
            paths.append(out_dir / fname)
        lay = out_dir / f"{self.name}.json"
        lay.write_text(json.dumps(self.layout, indent=2))
        return paths + [lay]


def objective_name(problem: Problem, policy, N: int, H: int, literal_sign: bool,
                   kernel: str) -> str:
    """C identifier for an objective of these shapes."""
    pol = f"nc{policy.nc}" if isinstance(policy, RBFPolicy) else f"lin{policy.n_params}"
    return (f"aepilco_obj_{problem.name}_N{N}_H{H}_{pol}_{kernel}"
            f"{'_lit' if literal_sign else ''}")


def _block_bases(problem: Problem, policy, N: int) -> list[tuple[str, tuple]]:
    """(ckernel base name, block_source args) of the blocks an objective calls."""
    out = [(f"gpblock_N{N}_D{problem.n_gp_in}_E{problem.n_state}_L1",
            (N, problem.n_gp_in, problem.n_state, True))]
    if isinstance(policy, RBFPolicy):
        out.append((f"gpblock_N{policy.nc}_D{policy.P}_E{policy.U}_L0",
                    (policy.nc, policy.P, policy.U, False)))
    return out


def value_grad_function(problem: Problem, policy, N: int, H: int, *,
                        literal_sign: bool = False, kernel: str = "block",
                        name: str | None = None) -> ca.Function:
    """The (J, dJ/dtheta) Function to generate (horizon as call nodes; see module doc)."""
    if kernel not in CODEGEN_KERNELS:
        raise ValueError(f"kernel must be one of {CODEGEN_KERNELS}, got {kernel!r}")
    qk = ckernel.qkernel_compiled if kernel == "block" else qkernel_graph
    fns = build_objective(problem, policy, N, H, kernel=qk, horizon_mode="call",
                          literal_sign=literal_sign)
    vg = fns.value_grad
    ins = vg.mx_in()
    name = name or objective_name(problem, policy, N, H, literal_sign, kernel)
    return ca.Function(name, ins, vg.call(ins), list(INPUT_NAMES), ["J", "dJ_dtheta"])


def _layout(problem: Problem, policy, N: int, H: int, literal_sign: bool, fn: ca.Function,
            kernel: str, name: str) -> dict:
    ins = [{"name": fn.name_in(i), "shape": [fn.size1_in(i), fn.size2_in(i)]}
           for i in range(fn.n_in())]
    outs = [{"name": fn.name_out(i), "shape": [fn.size1_out(i), fn.size2_out(i)]}
            for i in range(fn.n_out())]
    return {"function": name, "problem": problem.name, "N": N, "H": H,
            "n_params": policy.n_params, "literal_sign": literal_sign, "kernel": kernel,
            "signature": f"int {name}(const double** arg, double** res, long long int* iw, "
                         f"double* w, int mem); work sizes from {name}_work()",
            "storage": "dense, column-major (Fortran order); iK (N, N*E) = [iK_1 ... iK_E]",
            "J": "sum_t E[c_t] - alpha sum_t ln|Sigma_t|" if not literal_sign
                 else "sum_t E[c_t] + alpha sum_t ln|Sigma_t| (Eq. 12 as printed)",
            "inputs": ins, "outputs": outs}


def generate_objective(problem, N: int, *, policy=None, n_centres: int | None = None,
                       H: int | None = None, literal_sign: bool = False,
                       kernel: str = "block") -> GeneratedObjective:
    """C sources of J and dJ/dtheta for ``problem`` (name or Problem) with N GP points."""
    prob = get_problem(problem) if isinstance(problem, str) else problem
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 1:
        raise ValueError(f"N must be a positive integer, got {N!r}")
    H = prob.horizon if H is None else int(H)
    if policy is None:
        nc = prob.n_centres if n_centres is None else int(n_centres)
        policy = RBFPolicy(prob.n_policy_in, prob.n_actions, nc, tuple(prob.u_max))
    name = objective_name(prob, policy, int(N), H, literal_sign, kernel)
    fn = value_grad_function(prob, policy, int(N), H, literal_sign=literal_sign,
                             kernel=kernel, name=name)
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": True})
        cg.add(fn)
        cg.generate(tmp + os.sep)
        src = (Path(tmp) / f"{name}.c").read_text()
        hdr = (Path(tmp) / f"{name}.h").read_text()
    files = {}
    if kernel == "block":
        for base, args in _block_bases(prob, policy, int(N)):
            if base not in src:
                raise RuntimeError(f"generated objective does not call {base}")
            files[f"{name}_{base}.c"] = (block_source(*args, name=f"{name}_{base}"),
                                         BLOCK_FLAGS)
        src = src.replace("gpblock_N", f"{name}_gpblock_N")
    elif "gpblock_" in src:
        raise RuntimeError("graph objective unexpectedly calls an external kernel")
    files = {f"{name}.c": (src, None), f"{name}.h": (hdr, False), **files}
    return GeneratedObjective(name, files,
                              _layout(prob, policy, int(N), H, literal_sign, fn, kernel, name))


def compile_sources(gen: GeneratedObjective, so_path: Path,
                    flags: tuple[str, ...] | None = None) -> Path:
    """Compile every C file of ``gen`` (its own flags, else ``flags``, default
    DEFAULT_FLAGS[kernel]) and link ``so_path``."""
    flags = DEFAULT_FLAGS[gen.layout["kernel"]] if flags is None else tuple(flags)
    cc = ckernel.compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set CC)")
    so_path = Path(so_path)
    with tempfile.TemporaryDirectory() as tmp:
        for fname, (text, _fl) in gen.files.items():
            (Path(tmp) / fname).write_text(text)
        objs = []
        for fname, (_text, fl) in gen.files.items():
            if fl is False:  # a header
                continue
            obj = Path(tmp) / (fname[:-2] + ".o")
            cmd = [cc, *(fl or flags), "-fPIC", "-c", str(Path(tmp) / fname), "-o", str(obj)]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"compiling {fname} failed:\n{proc.stderr}")
            objs.append(str(obj))
        out = Path(tmp) / so_path.name
        # link without -ffast-math: gcc would add crtfastmath.o (FTZ/DAZ for the whole process)
        proc = subprocess.run([cc, "-shared", *objs, "-o", str(out), "-lm"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"linking {so_path.name} failed:\n{proc.stderr}")
        so_path.parent.mkdir(parents=True, exist_ok=True)
        os.replace(out, so_path)  # atomic: concurrent processes never load a partial file
    return so_path


#: In-process memo: (problem, policy, N, H, literal_sign, kernel, flags) -> (Function, .so).
_LOADED: dict = {}


def compiled_value_grad(problem: Problem, policy, N: int, H: int, *, literal_sign: bool,
                        kernel: str = "block", flags: tuple[str, ...] | None = None
                        ) -> tuple[ca.Function, Path]:
    """Loaded compiled (J, dJ/dtheta) Function and its library; compiled once per shape."""
    flags = DEFAULT_FLAGS[kernel] if flags is None else tuple(flags)
    key = (problem, policy, int(N), int(H), bool(literal_sign), kernel, tuple(flags))
    if key not in _LOADED:
        gen = generate_objective(problem, int(N), policy=policy, H=int(H),
                                 literal_sign=literal_sign, kernel=kernel)
        cc = ckernel.compiler()
        if cc is None:
            raise RuntimeError("no C compiler found (set CC)")
        so = ckernel.cache_dir() / f"{gen.name}_{gen.digest(tuple(flags), cc)}.so"
        if not so.exists():
            compile_sources(gen, so, tuple(flags))
        _LOADED[key] = (ca.external(gen.name, str(so)), so)
    return _LOADED[key]


def _infer_literal_sign(objective) -> bool:
    """Sign of the exploration term of an api.Objective, read off its breakdown at alpha = 1."""
    known = getattr(objective, "literal_sign", None)
    if known is not None:
        return bool(known)
    data = objective.data_args()
    data[-1] = ca.DM(1.0)
    J, Ec, _, LD = objective.functions.breakdown(objective.initial_params(), *data)[:4]
    ld = float(ca.sum1(LD))
    if abs(ld) < 1e-8:
        raise ValueError("cannot tell the objective's sign (sum ln|Sigma_t| = 0); "
                         "pass literal_sign explicitly")
    s = (float(J) - float(ca.sum1(Ec))) / ld
    if abs(abs(s) - 1) > 1e-6:
        raise ValueError(f"objective is not sum E[c] +- alpha sum ln|Sigma| (ratio {s})")
    return s > 0


class CompiledObjective:
    """An api.Objective's J and dJ/dtheta through generated, compiled C.

    Same ``value_and_grad(theta)`` / ``n_params`` / ``initial_params()`` as api.Objective;
    other attributes (breakdown, policy, gp, functions, ...) are the wrapped objective's.
    The library is compiled once per shape (N, H, policy, sign, kernel, flags) and cached on
    disk by a hash of its sources, so later trials and processes only load it.
    """

    def __init__(self, objective, *, kernel: str = "block",
                 flags: tuple[str, ...] | None = None, literal_sign: bool | None = None):
        self.objective = objective
        self.literal_sign = (_infer_literal_sign(objective) if literal_sign is None
                             else bool(literal_sign))
        self.kernel = kernel
        self.flags = DEFAULT_FLAGS[kernel] if flags is None else tuple(flags)
        self.function, self.library = compiled_value_grad(
            objective.problem, objective.policy, objective.gp.N, objective.H,
            literal_sign=self.literal_sign, kernel=kernel, flags=self.flags)
        self._data = objective.data_args()

    @property
    def n_params(self) -> int:
        return self.objective.n_params

    @property
    def H(self) -> int:
        return self.objective.H

    def initial_params(self) -> np.ndarray:
        return self.objective.initial_params()

    def value_and_grad(self, theta) -> tuple[float, np.ndarray]:
        """J (float) and dJ/dtheta (n_params,) at theta (n_params,), compiled."""
        th = ca.DM(as_array(theta, "theta", (self.n_params,)))
        J, g = self.function(th, *self._data)
        return float(J), np.array(g).ravel()

    def value(self, theta) -> float:
        return self.value_and_grad(theta)[0]

    def data_args(self) -> list:
        return list(self._data)

    def __getattr__(self, name):
        if name == "objective":  # not yet set (e.g. during unpickling)
            raise AttributeError(name)
        return getattr(self.objective, name)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``codegen`` (``objective`` and ``policy``) on an argparse subparsers object."""
    cg = subparsers.add_parser("codegen", help="write C code of the objective or a policy",
                               description="Write self-contained C (libc/libm only).")
    sub = cg.add_subparsers(dest="codegen_target", required=True)
    ob = sub.add_parser("objective", help="J and dJ/dtheta with data as inputs")
    ob.add_argument("system", help=f"one of: {', '.join(PROBLEMS)}")
    ob.add_argument("--N", type=int, required=True, help="GP points (or inducing inputs)")
    ob.add_argument("--n-centres", type=int, default=None)
    ob.add_argument("--horizon", type=int, default=None)
    ob.add_argument("--literal-sign", action="store_true",
                    help="Eq. 12's printed sign (alpha > 0 penalises entropy)")
    ob.add_argument("--kernel", choices=CODEGEN_KERNELS, default="block",
                    help="block: fused C moment-matching block (fast); graph: pure MX graph")
    ob.add_argument("--out", type=Path, default=Path("codegen"))
    ob.add_argument("--compile", action="store_true",
                    help="also build NAME.so with the system C compiler (-O1 for block, "
                    "-O3 for graph; the blocks at ckernel's flags)")
    po = sub.add_parser("policy", help="u = pi(x) of a saved run as C")
    po.add_argument("run_dir", type=Path)
    po.add_argument("--trial", type=int, default=None, help="default: the last trial")
    po.add_argument("--name", default="aepilco_policy", help="C function name")
    po.add_argument("--out", type=Path, default=None, help="default: RUN_DIR/codegen")
    po.add_argument("--compile", action="store_true",
                    help="also build NAME.so and check it against the Python policy")
    cg.set_defaults(handler=run)
    return cg


def run(args) -> int:
    """Run ``aepilco codegen ...``; 0 on success, 2 on bad input, 1 if compiling fails."""
    try:
        if args.codegen_target == "objective":
            if args.system not in PROBLEMS:
                raise ValueError(f"unknown system {args.system!r}; known: {', '.join(PROBLEMS)}")
            for opt in ("N", "n_centres", "horizon"):
                v = getattr(args, opt)
                if v is not None and v < 1:
                    raise ValueError(f"--{opt.replace('_', '-')} must be >= 1, got {v}")
            gen = generate_objective(args.system, args.N, n_centres=args.n_centres,
                                     H=args.horizon, literal_sign=args.literal_sign,
                                     kernel=args.kernel)
            paths = gen.write(args.out)
            for p in paths:
                print(p)
            if args.compile:
                so = compile_sources(gen, args.out / f"{gen.name}.so")
                print(f"{so} (load with casadi.external({gen.name!r}, {str(so)!r}))")
            return 0
        paths = generate_policy(args.run_dir, args.out, name=args.name, trial=args.trial)
        for p in paths:
            print(p)
        if args.compile:
            so = compile_c(paths[0])
            prob, policy, theta, _ = load_run_policy(args.run_dir, args.trial)
            err = check_policy(so, args.name, prob, policy, theta)
            print(f"{so}: largest difference to the Python policy on 300 random states, "
                  f"in units of its rounding scale: {err:.2e} (limit 1e-12)")
            return 0 if err < 1e-12 else 1
        return 0
    except ValueError as exc:
        print(f"aepilco codegen: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f"aepilco codegen: {exc}", file=sys.stderr)
        return 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="aepilco")
    add_parser(ap.add_subparsers(dest="command", required=True))
    return run(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
