"""A compiled implementation of the Q kernel (qkernel.py) with its own exact adjoint.

CasADi's interpreter runs the N x N products and exponentials of qkernel_graph with plain
loops; this module writes a fused C loop for the same reductions and for their reverse mode
(adj1_<name>, which CasADi's ``external`` picks up by name), compiles it with the system C
compiler once per (N, D, variant, flags) and loads it as a casadi Function. The reverse pass
recomputes exp(L) rather than storing H * E(E+1)/2 N x N matrices.

Forward:  s = wa^T Q wb,  t = sum(W * Q),  Q = exp(u 1^T + 1 v^T + A B^T)
Reverse:  G = (s_bar wa wb^T + t_bar W) * Q;  u_bar = G 1, v_bar = G^T 1, A_bar = G B,
          B_bar = G^T A, wa_bar = s_bar Q wb, wb_bar = s_bar Q^T wa, W_bar = t_bar Q.
The tests compare values and adjoints with the pure graph at 1e-10 relative.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from functools import cache
from pathlib import Path

import casadi as ca

from .kernel_block import block_source

#: Compiler flags. -ffast-math lets gcc vectorise exp through glibc's libmvec (see bench/);
#: -funroll-loops is worth ~6% on the block's reverse pass (256-bit vectors: 25% slower).
DEFAULT_FLAGS = ("-O3", "-ffast-math", "-march=native", "-mprefer-vector-width=512",
                 "-funroll-loops", "-fPIC", "-shared")

_TEMPLATE = r"""
#include <math.h>
#define casadi_real double
#define casadi_int long long int
#define N_ {N}
#define D_ {D}
#define TR_ {TR}
#define EXPORT __attribute__((visibility("default")))

static const casadi_int sp_vecN[3] = {{N_, 1, 1}};
static const casadi_int sp_matND[3] = {{N_, D_, 1}};
static const casadi_int sp_matNN[3] = {{N_, N_, 1}};
static const casadi_int sp_scalar[3] = {{1, 1, 1}};
static const casadi_int sp_empty[4] = {{1, 1, 0, 0}};

/* inputs: A B u v wa wb [W]; outputs: s [t] */
#define NIN (6 + TR_)
#define NOUT (1 + TR_)
static const casadi_int* sp_in(casadi_int i) {{
  switch (i) {{ case 0: case 1: return sp_matND; case 6: return sp_matNN; default: return sp_vecN; }}
}}

static void fwd(const double* A, const double* B, const double* u, const double* v,
                const double* wa, const double* wb, const double* W, double* s, double* t) {{
  double ss = 0, tt = 0;
  for (casadi_int j = 0; j < N_; ++j) {{
    double bj[D_];
    for (int d = 0; d < D_; ++d) bj[d] = B[j + d * N_];
    const double vj = v[j];
    double cs = 0, ct = 0;
    for (casadi_int i = 0; i < N_; ++i) {{
      double L = u[i] + vj;
      for (int d = 0; d < D_; ++d) L += A[i + d * N_] * bj[d];
      const double e = exp(L);
      cs += wa[i] * e;
#if TR_
      ct += W[i + j * N_] * e;
#endif
    }}
    ss += cs * wb[j];
    tt += ct;
  }}
  *s = ss;
  if (t) *t = tt;
}}

static void adj(const double* restrict A, const double* restrict B, const double* restrict u,
                const double* restrict v, const double* restrict wa, const double* restrict wb,
                const double* restrict W, double sb, double tb, double* restrict Ab,
                double* restrict Bb, double* restrict ub, double* restrict vb,
                double* restrict wab, double* restrict wbb, double* restrict Wb) {{
  /* two passes per column j so that each inner loop vectorises: exp(L) first, then sums */
  static double e[N_], g[N_];
  for (casadi_int k = 0; k < N_ * D_; ++k) {{ Ab[k] = 0; Bb[k] = 0; }}
  for (casadi_int k = 0; k < N_; ++k) {{ ub[k] = 0; wab[k] = 0; }}
  for (casadi_int j = 0; j < N_; ++j) {{
    double bj[D_];
    for (int d = 0; d < D_; ++d) bj[d] = B[j + d * N_];
    const double vj = v[j], swbj = sb * wb[j];
    for (casadi_int i = 0; i < N_; ++i) {{
      double L = u[i] + vj;
      for (int d = 0; d < D_; ++d) L += A[i + d * N_] * bj[d];
      e[i] = exp(L);
    }}
#if TR_
    if (Wb)  /* CasADi passes NULL when nothing consumes W_bar (iK is data) */
      for (casadi_int i = 0; i < N_; ++i) Wb[i + j * N_] = tb * e[i];
#endif
    double gv = 0, gwb = 0;
    for (casadi_int i = 0; i < N_; ++i) {{
      double gi = swbj * wa[i] * e[i];
#if TR_
      gi += tb * W[i + j * N_] * e[i];
#endif
      g[i] = gi;
      ub[i] += gi;
      gv += gi;
      wab[i] += swbj * e[i];
      gwb += wa[i] * e[i];
    }}
    for (int d = 0; d < D_; ++d) {{
      const double* restrict Ad = A + d * N_;
      double* restrict Abd = Ab + d * N_;
      double acc = 0;
      for (casadi_int i = 0; i < N_; ++i) {{
        Abd[i] += g[i] * bj[d];
        acc += g[i] * Ad[i];
      }}
      Bb[j + d * N_] = acc;
    }}
    vb[j] = gv;
    wbb[j] = sb * gwb;
  }}
}}

EXPORT int {NAME}(const double** arg, double** res, casadi_int* iw, double* w, int mem) {{
  double t = 0;
  fwd(arg[0], arg[1], arg[2], arg[3], arg[4], arg[5], TR_ ? arg[6] : 0, res[0] ? res[0] : &t,
      TR_ ? res[1] : 0);
  return 0;
}}
EXPORT casadi_int {NAME}_n_in(void) {{ return NIN; }}
EXPORT casadi_int {NAME}_n_out(void) {{ return NOUT; }}
EXPORT const casadi_int* {NAME}_sparsity_in(casadi_int i) {{ return sp_in(i); }}
EXPORT const casadi_int* {NAME}_sparsity_out(casadi_int i) {{ return sp_scalar; }}
EXPORT const char* {NAME}_name_in(casadi_int i) {{
  static const char* n[] = {{"A", "B", "u", "v", "wa", "wb", "W"}}; return n[i];
}}
EXPORT const char* {NAME}_name_out(casadi_int i) {{
  static const char* n[] = {{"s", "t"}}; return n[i];
}}

/* reverse: inputs A B u v wa wb [W] out_s [out_t] adj_s [adj_t]; outputs adj_A .. [adj_W] */
EXPORT int adj1_{NAME}(const double** arg, double** res, casadi_int* iw, double* w, int mem) {{
  const int o = NIN + NOUT;  /* first adjoint seed */
  const double sb = arg[o] ? *arg[o] : 0, tb = (TR_ && arg[o + 1]) ? *arg[o + 1] : 0;
  static double scratchND[2][N_ * D_], scratchN[4][N_];
  adj(arg[0], arg[1], arg[2], arg[3], arg[4], arg[5], TR_ ? arg[6] : 0, sb, tb,
      res[0] ? res[0] : scratchND[0], res[1] ? res[1] : scratchND[1],
      res[2] ? res[2] : scratchN[0], res[3] ? res[3] : scratchN[1],
      res[4] ? res[4] : scratchN[2], res[5] ? res[5] : scratchN[3],
      TR_ ? res[6] : 0);
  return 0;
}}
EXPORT casadi_int adj1_{NAME}_n_in(void) {{ return NIN + 2 * NOUT; }}
EXPORT casadi_int adj1_{NAME}_n_out(void) {{ return NIN; }}
EXPORT const casadi_int* adj1_{NAME}_sparsity_in(casadi_int i) {{
  if (i < NIN) return sp_in(i);
  if (i < NIN + NOUT) return sp_empty;
  return sp_scalar;
}}
EXPORT const casadi_int* adj1_{NAME}_sparsity_out(casadi_int i) {{ return sp_in(i); }}
"""


def cache_dir() -> Path:
    """Where compiled kernels live: $AEPILCO_CACHE or ~/.cache/aepilco_sym."""
    root = os.environ.get("AEPILCO_CACHE") or Path.home() / ".cache" / "aepilco_sym"
    path = Path(root) / "kernels"
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiler() -> str | None:
    """The C compiler to use ($CC, else cc/gcc/clang on PATH), or None."""
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return cand
    return None


def _cpu_tag() -> str:
    """CPU identity for the cache key: -march=native code must not move to another CPU."""
    try:
        info = Path("/proc/cpuinfo").read_text()
        lines = [ln for ln in info.splitlines() if ln.startswith(("model name", "flags"))][:2]
        return platform.machine() + "|".join(lines)
    except OSError:
        return platform.machine() + platform.processor()


def kernel_source(N: int, D: int, with_trace: bool, name: str) -> str:
    """C source of the kernel and its adjoint for fixed sizes."""
    return _TEMPLATE.format(N=N, D=D, TR=int(with_trace), NAME=name)


#: Bumped whenever the way a kernel is built changes, so cached .so files are rebuilt.
BUILD_RECIPE = "2: compile with flags, link plain"


def _build(base: str, src: str, flags: tuple[str, ...]) -> ca.Function:
    """Compile ``src`` (exporting ``base`` and ``adj1_<base>``) into the cache; load it."""
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set CC); use kernel='graph' instead")
    recipe = f"{BUILD_RECIPE}|{src}|{' '.join(flags)}|{cc}|{_cpu_tag()}"
    digest = hashlib.sha1(recipe.encode()).hexdigest()[:12]
    so = cache_dir() / f"{base}_{digest}.so"
    if not so.exists():
        with tempfile.TemporaryDirectory() as tmp:
            c_file = Path(tmp) / f"{base}.c"
            c_file.write_text(src)
            out, obj = Path(tmp) / so.name, Path(tmp) / f"{base}.o"
            # compile with the flags, link without them: linking with -ffast-math adds
            # crtfastmath.o, whose constructor turns on flush-to-zero for the whole process
            cflags = [f for f in flags if f != "-shared"]
            for cmd in ([cc, *cflags, "-c", str(c_file), "-o", str(obj)],
                        [cc, "-shared", str(obj), "-o", str(out), "-lm"]):
                proc = subprocess.run(cmd, capture_output=True, text=True)
                if proc.returncode != 0:
                    raise RuntimeError(f"building {c_file.name} failed:\n{proc.stderr}")
            os.replace(out, so)  # atomic: concurrent processes never load a partial file
    return ca.external(base, str(so))


@cache
def qkernel_compiled(N: int, D: int, with_trace: bool,
                     flags: tuple[str, ...] = DEFAULT_FLAGS) -> ca.Function:
    """casadi Function with the signature of qkernel_graph(N, D, with_trace), compiled C."""
    tag = "tr" if with_trace else "s"
    base = f"qkernel_{tag}_N{N}_D{D}"
    return _build(base, kernel_source(N, D, with_trace, base), flags)


@cache
def gp_block_compiled(N: int, D: int, E: int, latent: bool,
                      flags: tuple[str, ...] = DEFAULT_FLAGS) -> ca.Function:
    """The compiled GP-moments block of kernel_block.py (inputs X, m, beta, hyp, iB, ldGa, T,
    ldG[, iK]; outputs M, C, s[, t]) with its exact adjoint."""
    base = f"gpblock_N{N}_D{D}_E{E}_L{int(latent)}"
    return _build(base, block_source(N, D, E, latent, base), flags)


#: gp_moments_expr(kernel=qkernel_compiled) runs its whole N-sized part through this block.
qkernel_compiled.moments_block = gp_block_compiled
