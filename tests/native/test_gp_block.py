"""The compiled GP-moments block (native/c/gp_block.c) against the pure graph of
gp_moments_expr, and the shipped C sources on their own."""

from __future__ import annotations

import ctypes
import subprocess
from importlib import resources

import casadi as ca
import numpy as np
import pytest

from aepilco_sym.blocks.gp_moments import gp_moments_expr
from aepilco_sym.native import compiler, gp_block_compiled, set_block_threads

from conftest import random_cov, random_gp, rel_err

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")

NAMES = ("m", "S", "X", "beta", "hyp", "iK")


def _upper_sym(iK, N, E):
    """iK read as E symmetric blocks from their upper triangles (what the block reads)."""
    blocks = []
    for a in range(E):
        U = ca.triu(iK[:, a * N:(a + 1) * N])
        blocks.append(U + U.T - ca.diag(ca.diag(U)))
    return ca.horzcat(*blocks)


def _problem(seed, N, D, E, S_zero=False):
    rng = np.random.default_rng(seed)
    gp = random_gp(rng, N, D, E)
    m = 0.5 * rng.standard_normal(D)
    S = np.zeros((D, D)) if S_zero else random_cov(rng, D, 0.4)
    return [m, S, gp.X, gp.beta, gp.hyp, gp.iK_stacked()], rng


def _eval(backend, vals, latent, weights, outputs="all", upper=False, wrt=NAMES):
    """Weighted sum of the chosen outputs and its gradient w.r.t. the inputs ``wrt``."""
    N, D = vals[2].shape
    E = vals[3].shape[1]
    syms = [ca.MX.sym(n, *np.atleast_2d(v).shape if v.ndim > 1 else (v.size,))
            for n, v in zip(NAMES, vals, strict=True)]
    iK = (_upper_sym(syms[5], N, E) if upper else syms[5]) if latent else None
    M, Sy, C = gp_moments_expr(*syms[:5], iK, backend=backend)
    parts = {"M": M, "S_y": ca.vec(Sy), "C": ca.vec(C)}
    keep = parts if outputs == "all" else {k: parts[k] for k in outputs}
    out = ca.vertcat(*keep.values())
    wts = ca.DM(weights[: out.shape[0]])
    J = ca.dot(wts, out)
    grads = [ca.gradient(J, s) for n, s in zip(NAMES, syms, strict=True) if n in wrt]
    f = ca.Function("f", syms, [ca.vertcat(M, ca.vec(Sy), ca.vec(C)), *grads])
    res = f(*vals)
    return np.array(res[0]).ravel(), [np.array(r) for r in res[1:]]


@pytest.mark.parametrize("N,D,E,latent,S_zero", [(31, 3, 3, True, False), (17, 6, 4, True, False),
                                                 (40, 5, 1, False, False), (12, 2, 2, False, True),
                                                 (25, 4, 2, True, True), (9, 1, 1, True, False)])
def test_block_matches_graph(N, D, E, latent, S_zero):
    vals, rng = _problem(N + D + E, N, D, E, S_zero)
    w = rng.standard_normal(E + E * E + D * E)
    v0, g0 = _eval("graph", vals, latent, w)
    v1, g1 = _eval("compiled", vals, latent, w)
    assert rel_err(v1, v0) < 1e-12
    for name, a, b in zip(NAMES[:5], g1, g0, strict=False):
        assert rel_err(a, b) < 1e-11, name
    if latent:  # iK: the graph reading the upper triangles gives the same adjoint
        _, gu = _eval("graph", vals, latent, w, upper=True)
        assert rel_err(g1[5], gu[5]) < 1e-12
        assert np.linalg.norm(g1[5]) > 0
        assert rel_err(g1[5], g0[5]) > 1e-3  # ... which is not the full-matrix one


@pytest.mark.parametrize("outputs", [("M",), ("C",), ("S_y",), ("M", "C")])
def test_block_partial_outputs(outputs):
    """Seeds CasADi leaves out (NULL) and outputs nobody reads are handled."""
    N, D, E = 21, 3, 2
    vals, rng = _problem(7, N, D, E)
    w = rng.standard_normal(E + E * E + D * E)
    v0, g0 = _eval("graph", vals, True, w, outputs)
    v1, g1 = _eval("compiled", vals, True, w, outputs)
    assert rel_err(v1, v0) < 1e-12
    for name, a, b in zip(NAMES[:5], g1, g0, strict=False):
        if np.linalg.norm(b) == 0:
            assert np.linalg.norm(a) == 0, name
        else:
            assert rel_err(a, b) < 1e-11, name


def test_block_nonsymmetric_matrix_inputs():
    """iB and T are read through their symmetric parts: the adjoints are exact for any input."""
    N, D, E = 15, 3, 2
    P = E * (E + 1) // 2
    rng = np.random.default_rng(11)
    f = gp_block_compiled(N, D, E, True)
    vals = [f.size_in(i) for i in range(f.n_in())]
    vals = [0.3 * rng.standard_normal(s) for s in vals]
    vals[4] += np.hstack([np.eye(D)] * E)  # iB, T near identity blocks: moderate exponents
    vals[6] = 0.3 * vals[6] + np.hstack([0.5 * np.eye(D)] * P)
    syms = [ca.MX.sym(f.name_in(i), *f.size_in(i)) for i in range(f.n_in())]
    out = ca.vertcat(*[ca.vec(o) for o in f(*syms)])
    w = ca.DM(rng.standard_normal(out.shape[0]))
    J = ca.dot(w, out)
    g = ca.Function("g", syms, [J, *[ca.gradient(J, s) for s in syms[4:8]]])
    res = g(*vals)
    for k, i in enumerate(range(4, 8)):  # iB, ldGa, T, ldG by central differences
        x0 = np.array(vals[i], float)
        fd = np.zeros_like(x0)
        for idx in np.ndindex(x0.shape):
            for sgn in (1, -1):
                v = [np.array(a, float) for a in vals]
                v[i][idx] += sgn * 1e-6
                fd[idx] += sgn * float(g(*v)[0]) / 2e-6
        assert rel_err(np.array(res[1 + k]), fd) < 1e-7, f.name_in(i)


@pytest.mark.parametrize("latent", [True, False])
def test_block_numbers_do_not_depend_on_threads(latent):
    """Pairs run on several threads; their shares are summed in pair order, so 1, 2 and 3
    threads give bit-identical values and gradients."""
    vals, rng = _problem(5, 37, 4, 3)
    w = rng.standard_normal(3 + 9 + 12)
    results = []
    try:
        for n in (1, 2, 3):
            set_block_threads(n)
            results.append(_eval("compiled", vals, latent, w))
    finally:
        set_block_threads(None)
    for v, g in results[1:]:
        assert np.array_equal(v, results[0][0])
        for a, b in zip(g, results[0][1], strict=True):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("N,D,E,latent", [(31, 3, 3, True), (17, 6, 4, True),
                                           (40, 5, 1, False), (9, 1, 1, True)])
def test_block_gradient_in_m_and_S_alone(N, D, E, latent):
    """Differentiated in m and S only (the latent GP in a policy search), CasADi asks the
    block for no adjoint of X, beta, hyp or iK, and the block takes its lean reverse sweep:
    the same gradients as the graph's."""
    vals, rng = _problem(N + 2 * D + E, N, D, E)
    w = rng.standard_normal(E + E * E + D * E)
    g = {b: _eval(b, vals, latent, w, wrt=("m", "S"))[1] for b in ("graph", "compiled")}
    for name, a, b in zip(("m", "S"), g["compiled"], g["graph"], strict=True):
        assert np.linalg.norm(b) > 0
        assert rel_err(a, b) < 1e-11, name


def _adj(f, args, seeds, skip, K=1):
    """The block's adjK_ called directly on K directions (``seeds``: one list of output
    seeds per direction), with NULL for the adjoints in ``skip``; each input's adjoints as
    a (K, nnz) array."""
    from aepilco_sym.native.gp_block import _loaded

    lib = _loaded[f.name()]
    ptr = ctypes.POINTER(ctypes.c_double)
    cols = [np.asfortranarray(np.atleast_1d(np.asarray(a, float))) for a in args]
    cols += [np.concatenate([np.asarray(d[i], float).ravel(order="F") for d in seeds])
             for i in range(f.n_out())]  # the directions' seeds side by side
    arg = (ptr * (len(args) + 2 * f.n_out()))()
    for i, c in enumerate(cols[:len(args)]):
        arg[i] = c.ctypes.data_as(ptr)
    for i, c in enumerate(cols[len(args):]):  # the nominal outputs stay NULL
        arg[len(args) + f.n_out() + i] = c.ctypes.data_as(ptr)
    outs = [np.zeros(K * f.nnz_in(i)) for i in range(f.n_in())]
    res = (ptr * f.n_in())()
    for i, o in enumerate(outs):
        res[i] = None if f.name_in(i) in skip else o.ctypes.data_as(ptr)
    assert getattr(lib, f"adj{K}_{f.name()}")(arg, res, None, None, 0) == 0
    return {f.name_in(i): o.reshape(K, -1) for i, o in enumerate(outs)}


def _adj1(f, args, seeds, skip):
    return {name: a[0].reshape(f.size_in(f.index_in(name)), order="F")
            for name, a in _adj(f, args, [seeds], skip).items()}


def _block_args(rng, vals, f, latent):
    """Inputs of the block f (iB, ldGa, T, ldG made up around the problem's S)."""
    m, S, X, beta, hyp, iK = vals
    D, E = X.shape[1], beta.shape[1]
    P = E * (E + 1) // 2
    return [X, m, beta, hyp, np.hstack([np.linalg.inv(S + np.diag(np.exp(2 * hyp[:D, a])))
                                        for a in range(E)]),
            rng.uniform(0.1, 1, E), np.hstack([0.2 * random_cov(rng, D) for _ in range(P)]),
            rng.uniform(0.1, 1, P)] + ([iK] if latent else [])


@pytest.mark.parametrize("latent", [True, False])
def test_the_lean_reverse_sweep_gives_the_full_ones_adjoints(latent):
    """Without the adjoints of X, beta, hyp (and iK) the reverse sweep leaves out zeta_b's
    rows and the weights' sums (gp_block.c, lean); the adjoints of m, iB, ldGa, T and ldG
    it returns are the full sweep's to round-off."""
    N, D, E = 23, 4, 3
    vals, rng = _problem(3, N, D, E)
    f = gp_block_compiled(N, D, E, latent)
    args = _block_args(rng, vals, f, latent)
    seeds = [rng.standard_normal(f.size_out(i)) for i in range(f.n_out())]
    full = _adj1(f, args, seeds, skip=())
    lean = _adj1(f, args, seeds, skip=("X", "beta", "hyp", "iK"))
    for name in ("m", "iB", "ldGa", "T", "ldG"):
        assert np.linalg.norm(full[name]) > 0, name
        assert rel_err(lean[name], full[name]) < 1e-12, name
    assert not np.any(lean["X"]) and not np.any(lean["hyp"])  # NULL: nothing written


@pytest.mark.parametrize("latent", [True, False])
@pytest.mark.parametrize("lean", [True, False])
def test_the_reverse_in_k_directions_is_k_single_ones(latent, lean):
    """adj2_, adj4_ and adj8_ (CasADi's batches of a many-direction reverse) give what adj1_
    gives per direction: the same doubles when it runs adj1_'s code K times; from the unit
    seeds' sweeps (gp_block.c, block_adjK) to round-off in the lean case. Some directions
    have no seed for s or t, as a constraint Jacobian's rows before a step do."""
    N, D, E = 19, 3, 3
    vals, rng = _problem(7, N, D, E)
    f = gp_block_compiled(N, D, E, latent)
    args = _block_args(rng, vals, f, latent)
    skip = ("X", "beta", "hyp", "iK") if lean else ()
    for K in (2, 4, 8):
        seeds = [[rng.standard_normal(f.size_out(i)) for i in range(f.n_out())]
                 for _ in range(K)]
        seeds[0][2][:] = 0  # a direction without a seed on s
        if latent:
            seeds[-1][3][:] = 0  # ... and one without one on t
        many = _adj(f, args, seeds, skip, K)
        for d in range(K):
            one = _adj(f, args, [seeds[d]], skip)
            for name, a in many.items():
                b = one[name][0]
                if name in skip or not np.any(b):  # not asked for, or no seed reaches it
                    assert not np.any(a[d]), (K, d, name)
                elif lean:
                    assert rel_err(a[d], b) < 1e-12, (K, d, name)
                else:
                    assert np.array_equal(a[d], b), (K, d, name)
            assert np.linalg.norm(many["T"][d]) > 0 or d == 0


@pytest.mark.parametrize("latent", [True, False])
def test_the_reverse_in_8_directions_does_not_depend_on_threads(latent):
    """adj8_'s lean path (the bases' sweeps, then each direction's pairs from them) gives the
    same doubles on 1, 2 and 3 threads."""
    N, D, E = 21, 3, 3
    vals, rng = _problem(8, N, D, E)
    f = gp_block_compiled(N, D, E, latent)
    args = _block_args(rng, vals, f, latent)
    seeds = [[rng.standard_normal(f.size_out(i)) for i in range(f.n_out())] for _ in range(8)]
    skip = ("X", "beta", "hyp", "iK")
    results = []
    try:
        for n in (1, 2, 3):
            set_block_threads(n)
            results.append(_adj(f, args, seeds, skip, 8))
    finally:
        set_block_threads(None)
    assert np.any(results[0]["T"])
    for r in results[1:]:
        for name, a in r.items():
            assert np.array_equal(a, results[0][name]), name


def test_a_constraint_jacobian_takes_the_8_direction_reverse():
    """The chance constraints' Jacobian (one reverse direction per row, with more policy
    parameters than rows) reaches the latent GP's block as batches of 8 directions (adj8_),
    and its rows are the rows' gradients by one-direction reverses (adj1_ only). On this
    instance the two graphs differ by 1.5e-7 (relative) with adj1_ alone (the code before
    adjK_), so the tolerance catches a wrong combination, not round-off; the block's own
    test above holds adjK_ to 1e-12."""
    from aepilco_sym import make_objective
    from aepilco_sym.problems import get_problem

    p = get_problem("cartpole")
    rng = np.random.default_rng(4)
    obj = make_objective(p, None, None, gp=random_gp(rng, 12, p.n_gp_in, p.n_state),
                         n_centres=50, constraints=[("x", -0.35, 0.35)], risk=0.01)
    cg = obj.functions.constraints
    f = cg.derivs("step")
    called = [f.instruction_MX(k).which_function().name() for k in range(f.n_instructions())
              if f.instruction_id(k) == ca.OP_CALL]
    assert called.count(f"adj8_gpblock_N12_D{p.n_gp_in}_E{p.n_state}_L1") > 0
    rows = ca.Function("rows", cg._ins, [cg._g])
    back = rows.reverse(1)  # inputs, the rows, a seed on them -> the inputs' adjoints
    args = [ca.DM(obj.initial_params()), *obj.start_data()[0], *obj._con]
    g = rows(*args)
    eye = np.eye(g.numel())
    ref = np.vstack([np.array(back(*args, g, ca.DM(e))[0]).ravel() for e in eye])
    jac = np.array(f(*args)[3])
    assert np.linalg.norm(ref) > 0
    assert rel_err(jac, ref) < 1e-6


def _eval_in_child(vals, w, queue):
    queue.put(_eval("compiled", vals, True, w)[0])


def test_a_process_forked_after_threaded_calls_can_use_the_block():
    """A child forked after threaded evaluations (what multiprocessing does by default on
    Linux) rebuilds the block's worker pool and runs it, instead of hanging (OpenMP did)."""
    import multiprocessing as mp

    vals, rng = _problem(5, 37, 4, 3)
    w = rng.standard_normal(3 + 9 + 12)
    set_block_threads(2)
    try:
        v0 = _eval("compiled", vals, True, w)[0]
        ctx = mp.get_context("fork")
        queue = ctx.Queue()
        child = ctx.Process(target=_eval_in_child, args=(vals, w, queue))
        child.start()
        child.join(timeout=60)
        alive = child.is_alive()
        if alive:
            child.kill()
        assert not alive, "the forked child hung in the block"
        assert np.array_equal(queue.get(timeout=5), v0)
    finally:
        set_block_threads(None)


def test_block_threads_setting_refuses_bad_values(monkeypatch):
    from aepilco_sym.native import block_threads

    with pytest.raises(ValueError, match="0"):
        set_block_threads(0)
    monkeypatch.setenv("AEPILCO_THREADS", "two")
    with pytest.raises(ValueError, match="AEPILCO_THREADS.*'two'"):
        block_threads()
    monkeypatch.setenv("AEPILCO_THREADS", "3")
    assert block_threads() == 3


def test_threaded_block_source_compiles_cleanly(tmp_path):
    """The block with its thread pool (c/gp_pool.c appended), as built in-process."""
    from aepilco_sym.native.gp_block import block_source

    src = tmp_path / "blk.c"
    src.write_text(block_source(5, 2, 3, True, "blk", threaded=True))
    proc = subprocess.run([compiler(), "-std=c99", "-Wall", "-Werror", "-fsyntax-only",
                           "-pthread", str(src)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "#include <pthread.h>" not in block_source(5, 2, 3, True, "blk")  # codegen's


def test_loading_compiled_blocks_keeps_denormals():
    """Loading a block must not switch the process to flush-to-zero (crtfastmath.o)."""
    gp_block_compiled(7, 2, 2, True)
    gp_block_compiled(7, 2, 1, False)
    tiny = np.array([1e-310])
    assert (tiny * 1.0)[0] == 1e-310 and (tiny / 3)[0] > 0


@pytest.mark.parametrize("name, defines", [
    ("gp_block.c", ["-DN_=5", "-DD_=2", "-DE_=3", "-DLAT_=1", "-DNAME=blk"]),
    ("gp_block.c", ["-DN_=4", "-DD_=1", "-DE_=1", "-DLAT_=0", "-DNAME=blk"]),
    ("gp_block.c", []),  # its own defaults
    ("rbf_policy.c", []),
    ("linear_policy.c", []),
    ("policy_main.c", []),
])
def test_shipped_c_sources_compile_cleanly(name, defines, tmp_path):
    """The package's .c files are real C: -Wall -Werror, as any C tooling would see them."""
    src = resources.files("aepilco_sym.native") / "c" / name
    proc = subprocess.run([compiler(), "-std=c99", "-Wall", "-Werror", "-fsyntax-only",
                           *defines, str(src)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_the_kernel_exp_keeps_nan_and_the_zero_below_underflow():
    """The N x N sweeps' own exp (exp_): a NaN in T reaches s and t (and only them), and
    exponents far below -708 (points far apart) give exact zeros, not tiny numbers."""
    N, D, E = 9, 3, 2
    rng = np.random.default_rng(5)
    gp = random_gp(rng, N, D, E)
    f = gp_block_compiled(N, D, E, True)
    P = E * (E + 1) // 2
    args = [gp.X, gp.X.mean(0), gp.beta, gp.hyp, np.hstack([0.5 * np.eye(D)] * E), np.ones(E),
            np.hstack([0.3 * np.eye(D)] * P), np.ones(P), gp.iK_stacked()]
    M, C, s, t = (np.array(o) for o in f(*args))
    assert np.all(np.isfinite(s)) and np.all(np.isfinite(t))
    bad = list(args)
    bad[6] = bad[6].copy()
    bad[6][0, 0] = np.nan  # T of pair (0, 0)
    M2, C2, s2, t2 = (np.array(o) for o in f(*bad))
    assert np.isnan(s2[0]) and np.isnan(t2[0])
    assert np.array_equal(M2, M) and np.array_equal(C2, C)
    far = list(args)
    far[7] = np.full(P, 3000.0)  # ln|G| = 3000: every exponent below -1400
    _, _, s3, t3 = (np.array(o) for o in f(*far))
    assert np.all(s3 == 0.0) and np.all(t3 == 0.0)


def test_the_kernel_exp_is_within_one_ulp_of_libm(tmp_path):
    """exp_ (the sweeps' polynomial exp), built with the block's flags, against libm's scalar
    exp (a file of its own without -ffast-math, which would vectorise it through libmvec, a
    few ulp off) at 2e5 points of [-708, 709] and at the ends of its reduction interval."""
    from aepilco_sym.native.build import CSource, compile_shared
    from aepilco_sym.native.gp_block import BLOCK_FLAGS, block_source

    fast = block_source(4, 2, 1, True, "blk_exp") + (
        "\nvoid exp_fast(const double* x, double* y, long n) {\n"
        "  for (long i = 0; i < n; ++i) y[i] = exp_(x[i]);\n}\n"
        "void exp_nocheck(const double* x, double* y, long n) {\n"
        "  for (long i = 0; i < n; ++i) y[i] = exp_core(x[i]);\n}\n")
    ref = ("#include <math.h>\nvoid exp_ref(const double* x, double* y, long n) {\n"
           "  for (long i = 0; i < n; ++i) y[i] = exp(x[i]);\n}\n")
    so = compile_shared([CSource("blk_exp.c", fast, BLOCK_FLAGS),
                         CSource("exp_ref.c", ref, ("-O2",))], tmp_path / "blk_exp.so")
    lib = ctypes.CDLL(str(so))
    rng = np.random.default_rng(0)
    ln2 = np.log(2.0)
    ends = np.concatenate([k * ln2 + np.array([-0.5, 0.5]) * ln2 for k in range(-20, 21)])
    x = np.concatenate([rng.uniform(-708, 709, 100_000), rng.uniform(-5, 5, 100_000), ends,
                        np.nextafter(ends, np.inf), np.nextafter(ends, -np.inf)])
    ptr = ctypes.POINTER(ctypes.c_double)
    out = {}
    for name in ("exp_fast", "exp_ref", "exp_nocheck"):
        out[name] = np.empty_like(x)
        getattr(lib, name)(x.ctypes.data_as(ptr), out[name].ctypes.data_as(ptr),
                           ctypes.c_long(len(x)))
    ulps = np.abs(out["exp_fast"] - out["exp_ref"]) / np.spacing(out["exp_ref"])
    assert ulps.max() <= 1.0, (ulps.max(), x[np.argmax(ulps)])
    assert np.mean(ulps > 0) < 0.2  # mostly the same double as libm
    inside = np.abs(x) <= 700  # where the sweeps may take exp_core: the same doubles
    assert np.array_equal(out["exp_nocheck"][inside], out["exp_fast"][inside])


def _s_reference(X, m, hyp, T, ldG, beta):
    """s_k = beta_a^T Q_ab beta_b in numpy, Q_ij = exp(x_ij) with exp_'s ends (0 below -708,
    inf above 709): x_ij = lk_a,i + lk_b,j - ldG_k / 2 + (za_i + zb_j) Ts (za_i + zb_j)^T / 2,
    za = (X - m) / ell_a^2, lk_a = 2 ln sf_a - sum (X - m)^2 / ell_a^2 / 2 (gp_block.c)."""
    D, E = X.shape[1], beta.shape[1]
    nu = X - m
    z = [nu * np.exp(-2 * hyp[:D, a]) for a in range(E)]
    lk = [2 * hyp[D, a] - 0.5 * np.sum(nu * z[a], axis=1) for a in range(E)]
    out, k = [], 0
    for a in range(E):
        for b in range(a, E):
            Ts = T[:, k * D:(k + 1) * D]
            Ts = (Ts + Ts.T) / 2
            zz = z[a][:, None, :] + z[b][None, :, :]
            x = lk[a][:, None] + lk[b][None, :] - ldG[k] / 2 + 0.5 * np.einsum(
                "ijd,de,ije->ij", zz, Ts, zz)
            with np.errstate(over="ignore", invalid="ignore"):
                Q = np.where(x < -708, 0.0, np.exp(x))
                out.append(beta[:, a] @ Q @ beta[:, b])
            k += 1
    return np.array(out)


@pytest.mark.parametrize("shift", [0.0, 1380.0, 1410.0, 1440.0, 3000.0, -1380.0, -1425.0,
                                   -1450.0])
def test_the_sweeps_skip_exps_checks_only_inside_the_range(shift):
    """The sweeps take exp_core, exp_ without its checks, only where their bounds put every
    exponent inside [-700, 700]: ln|G| shifted so that the exponents lie inside, straddle
    -708, lie below it, or straddle 709 gives the reference's s each time (a pass that took
    exp_core at an exponent below -708 would give a garbage power of 2, not 0)."""
    N, D, E = 40, 3, 2
    rng = np.random.default_rng(11)
    gp = random_gp(rng, N, D, E)
    P = E * (E + 1) // 2
    A = rng.standard_normal((D, D))
    T = np.hstack([0.2 * (A @ A.T) + 0.1 * rng.standard_normal((D, D)) for _ in range(P)])
    ldG = np.full(P, shift) + 0.1 * rng.standard_normal(P)
    m = gp.X.mean(0)
    f = gp_block_compiled(N, D, E, True)
    args = [gp.X, m, gp.beta, gp.hyp, np.hstack([0.5 * np.eye(D)] * E), np.ones(E), T, ldG,
            gp.iK_stacked()]
    s = np.array(f(*args)[2]).ravel()
    ref = _s_reference(gp.X, m, gp.hyp, T, ldG, gp.beta)
    keep = np.isfinite(ref)  # exponents above 709 give inf, and inf - inf in the sums NaN
    assert np.all(~np.isfinite(s[~keep]))
    assert np.all(keep) == (shift > -1400)  # the cases are what they say
    if keep.any():  # round-off relative to the sum of |terms| (the sums cancel)
        terms = _s_reference(gp.X, m, gp.hyp, T, ldG, np.full_like(gp.beta,
                                                                    np.abs(gp.beta).max()))
        assert np.all(np.abs(s[keep] - ref[keep]) <= 1e-12 * terms[keep] + 1e-300), (s, ref)
