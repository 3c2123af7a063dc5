"""The objective with its gradient as self-contained C.

``generate_objective`` writes C for ``(theta, m0, S0, X, beta, iK, hyp, Cc, z, alpha) ->
(J, dJ/dtheta)`` (objective.INPUT_NAMES; CasADi's dense column-major layout, see the .json
written next to it), optionally with the policy predicted on noisy observations
(``noisy_input``, objective/propagate.py; the noise is read from hyp, so the inputs are the
same). The graph is built with the horizon as call nodes
(``horizon_mode="call"``): one step Function and its adjoint are generated once instead of H
inlined copies (40x less C; inlined code at N = 50 took ~10 min to compile). Two backends:

* ``"compiled"`` (default): the N-sized moment-matching work is the fused C block of
  native/c/gp_block.c with its exact adjoint. CasADi emits calls to it; its source goes into
  the same output (one translation unit per block, symbols prefixed with the objective's
  name), so the result is still self-contained C. The blocks are compiled with
  native.gp_block.BLOCK_FLAGS (exactly as in-process), the rest with DEFAULT_FLAGS. So are
  the blocks' D x D factorisations (CasADi's C of blocks/gp_moments.py's ``block_prep``, one
  more translation unit each, compiled with native.sx_c.SX_FLAGS as in-process).
* ``"graph"``: the pure MX graph (blocks/qkernel.py); one C file.

Both need nothing but libc and libm (the block's vectorised exp comes from glibc's libmvec,
which -lm links on x86-64 glibc).
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca

from ..blocks.gp_moments import block_prep, prep_name
from ..native.build import CSource, compile_shared
from ..native.gp_block import BLOCK_FLAGS, block_name, block_source
from ..native.sx_c import SX_FLAGS, sx_source
from ..objective.graph import INPUT_NAMES, build_objective
from ..policy.rbf import RBFPolicy
from ..problems.base import Problem
from ..util.validate import integer

#: Flags for the generated objective (not the blocks), per backend; bench/bench_codegen.py.
#: Both give the in-process numbers bit for bit. -ffast-math does not (1e-7..1e-6 relative
#: gradient changes: the RBF weights' ill-conditioned solve amplifies its reassociation) and
#: is not reliably faster. 'compiled': -O1 runs as fast as -O3 (the time is in the blocks,
#: which have their own flags) and compiles 1.5-3x faster; 'graph': -O3 is ~2x faster than -O1.
DEFAULT_FLAGS = {"compiled": ("-O1",), "graph": ("-O3",)}
CODEGEN_BACKENDS = ("compiled", "graph")


@dataclass(frozen=True)
class GeneratedObjective:
    """C sources of one objective: ``name`` is the exported function, ``source`` and
    ``header`` its own files, ``blocks`` (file name -> text) the GP blocks it calls,
    ``layout`` describes its arguments, and ``preps`` (file name -> text) the blocks' D x D
    factorisations."""

    name: str
    source: str
    header: str
    blocks: dict
    layout: dict
    preps: dict = field(default_factory=dict)

    def sources(self, flags: tuple[str, ...] | None = None) -> list[CSource]:
        """The files to compile: the objective with ``flags`` (default DEFAULT_FLAGS of its
        backend), each block with BLOCK_FLAGS, each factorisation with SX_FLAGS, and the
        header."""
        flags = DEFAULT_FLAGS[self.layout["backend"]] if flags is None else tuple(flags)
        return [CSource(f"{self.name}.c", self.source, flags),
                CSource(f"{self.name}.h", self.header, None),
                *[CSource(fname, text, BLOCK_FLAGS) for fname, text in self.blocks.items()],
                *[CSource(fname, text, SX_FLAGS) for fname, text in self.preps.items()]]

    def write(self, out_dir: Path) -> list[Path]:
        """Write every file and NAME.json (the layout) into ``out_dir``; returns the paths."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        paths = []
        for src in self.sources():
            (out_dir / src.name).write_text(src.text)
            paths.append(out_dir / src.name)
        lay = out_dir / f"{self.name}.json"
        lay.write_text(json.dumps(self.layout, indent=2))
        return paths + [lay]

    def compile(self, so_path: Path, flags: tuple[str, ...] | None = None) -> Path:
        """Build the shared library ``so_path`` (see ``sources`` for the flags)."""
        return compile_shared(self.sources(flags), so_path)


def objective_name(problem: Problem, policy, N: int, H: int, literal_sign: bool,
                   backend: str, noisy_input: bool = False) -> str:
    """C identifier for an objective of these shapes and options."""
    pol = f"nc{policy.nc}" if isinstance(policy, RBFPolicy) else f"lin{policy.n_params}"
    return (f"aepilco_obj_{problem.name}_N{N}_H{H}_{pol}_{backend}"
            f"{'_lit' if literal_sign else ''}{'_noisy' if noisy_input else ''}")


def _blocks_called(problem: Problem, policy, N: int) -> list[tuple[int, int, int, bool]]:
    """(N, D, E, latent) of the GP blocks an objective calls: the dynamics GP and, for the
    RBF policy, its mean GP."""
    out = [(N, problem.n_gp_in, problem.n_state, True)]
    if isinstance(policy, RBFPolicy):
        out.append((policy.nc, policy.P, policy.U, False))
    return out


def value_grad_function(problem: Problem, policy, N: int, H: int, *,
                        literal_sign: bool = False, backend: str = "compiled",
                        noisy_input: bool = False, name: str | None = None) -> ca.Function:
    """The (J, dJ/dtheta) Function to generate (horizon as call nodes; see module doc)."""
    if backend not in CODEGEN_BACKENDS:
        raise ValueError(f"backend must be one of {CODEGEN_BACKENDS}, got {backend!r}")
    fns = build_objective(problem, policy, N, H, backend=backend, horizon_mode="call",
                          literal_sign=literal_sign, noisy_input=bool(noisy_input))
    vg = fns.value_grad
    ins = vg.mx_in()
    name = name or objective_name(problem, policy, N, H, literal_sign, backend, noisy_input)
    return ca.Function(name, ins, vg.call(ins), list(INPUT_NAMES), ["J", "dJ_dtheta"])


def _layout(problem: Problem, policy, N: int, H: int, literal_sign: bool, fn: ca.Function,
            backend: str, name: str, noisy_input: bool) -> dict:
    ins = [{"name": fn.name_in(i), "shape": [fn.size1_in(i), fn.size2_in(i)]}
           for i in range(fn.n_in())]
    outs = [{"name": fn.name_out(i), "shape": [fn.size1_out(i), fn.size2_out(i)]}
            for i in range(fn.n_out())]
    return {"function": name, "problem": problem.name, "N": N, "H": H,
            "n_params": policy.n_params, "literal_sign": literal_sign, "backend": backend,
            "noisy_input": noisy_input,
            "signature": f"int {name}(const double** arg, double** res, long long int* iw, "
                         f"double* w, int mem); work sizes from {name}_work()",
            "storage": "dense, column-major (Fortran order); iK (N, N*E) = [iK_1 ... iK_E]",
            "J": "sum_t E[c_t] - alpha sum_t ln|Sigma_t|" if not literal_sign
                 else "sum_t E[c_t] + alpha sum_t ln|Sigma_t| (Eq. 12 as printed)",
            "inputs": ins, "outputs": outs}


def generate_objective(problem: Problem, N: int, *, policy=None, n_centres: int | None = None,
                       H: int | None = None, literal_sign: bool = False,
                       backend: str = "compiled", noisy_input: bool = False
                       ) -> GeneratedObjective:
    """C sources of J and dJ/dtheta for ``problem`` with N GP points (or inducing inputs);
    ``noisy_input``: the policy predicted on noisy observations (objective/propagate.py)."""
    if not isinstance(problem, Problem):
        raise ValueError(f"problem must be a Problem, got {problem!r}")
    N = integer(N, "N")
    H = problem.horizon if H is None else integer(H, "H")
    if policy is None:
        policy = RBFPolicy.for_problem(problem, n_centres)
    noisy_input = bool(noisy_input)
    name = objective_name(problem, policy, N, H, literal_sign, backend, noisy_input)
    fn = value_grad_function(problem, policy, N, H, literal_sign=literal_sign,
                             backend=backend, noisy_input=noisy_input, name=name)
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": True})
        cg.add(fn)
        cg.generate(tmp + os.sep)
        src = (Path(tmp) / f"{name}.c").read_text()
        hdr = (Path(tmp) / f"{name}.h").read_text()
    blocks, preps = {}, {}
    if backend == "compiled":
        for sizes in _blocks_called(problem, policy, N):
            base, prep = block_name(*sizes), prep_name(*sizes[1:3])
            if base not in src or prep not in src:
                raise RuntimeError(f"generated objective does not call {base} and {prep}")
            blocks[f"{name}_{base}.c"] = block_source(*sizes, name=f"{name}_{base}")
            # its symbols prefixed as the calls are (adj1_gpprep_... included)
            preps[f"{name}_{prep}.c"] = sx_source(block_prep(*sizes[1:3])).replace(
                "gpprep_D", f"{name}_gpprep_D")
        src = src.replace("gpblock_N", f"{name}_gpblock_N").replace("gpprep_D",
                                                                   f"{name}_gpprep_D")
    elif "gpblock_" in src or "gpprep_" in src:
        raise RuntimeError("graph objective unexpectedly calls an external block")
    return GeneratedObjective(name, src, hdr, blocks,
                              _layout(problem, policy, N, H, literal_sign, fn, backend, name,
                                      noisy_input), preps)
