# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 4. Code generation: the objective and the policy as C
#
# Every objective is a CasADi graph, so CasADi can write it out as C. `aepilco_sym.codegen`
# does it for J and dJ/dtheta (inputs: theta and the packed GP data, see NOTATION.md) and for a
# learned policy u = pi(x). This notebook generates both, compiles them with the system C
# compiler, loads them back (casadi.external; ctypes for the policy), checks that they give
# the in-process numbers and times them. The same from the shell:
#
#     aepilco codegen objective cartpole --N 200 --out codegen --compile
#     aepilco codegen policy runs/cartpole-pilco-seed0 --compile
#
# Two objective backends: `graph` is the pure MX graph as C; `compiled` uses the fused C
# moment-matching block (aepilco_sym/native/c/gp_block.c) whose source is written alongside.

# %%
import tempfile
import time
from pathlib import Path

import casadi as ca
import matplotlib.pyplot as plt
import numpy as np

import aepilco_sym as ae
from aepilco_sym import codegen, native
from aepilco_sym.policy import RBFPolicy, actions, default_log_lengthscales
from aepilco_sym.problems import CARTPOLE

from _common import QUICK, best_time, cartpole_gp_data, show, table

assert native.compiler() is not None, "this notebook needs a C compiler (set CC)"
t_start = time.perf_counter()
N, nc, H = (30, 6, 8) if QUICK else (200, 100, 40)
rng = np.random.default_rng(0)
X, Y, hyp = cartpole_gp_data(rng, N, angle_range=4.0)
work = Path(tempfile.mkdtemp(prefix="aepilco_codegen_"))
print(f"cart pole, N = {N}, {nc} centres, H = {H}; output in {work}")

# %% [markdown]
# ## Generate
# The horizon is kept as H calls of one step Function (`horizon_mode="call"`), so the C holds
# one step and its adjoint rather than H inlined copies.

# %%
gens = {}
for kernel in ("graph", "compiled"):
    t = time.perf_counter()
    gen = codegen.generate_objective(CARTPOLE, N, n_centres=nc, H=H, backend=kernel)
    files = gen.write(work / kernel)
    gens[kernel] = gen
    size = sum(len(src.text) for src in gen.sources())
    print(f"{kernel}: {len(gen.sources())} files, {size / 1e3:.0f} kB of C, "
          f"generated in {time.perf_counter() - t:.2f} s: {[f.name for f in files]}")
    for src in gen.sources():  # self-contained: standard C headers only
        for line in src.text.splitlines():
            if line.startswith("#include <"):
                assert line in ("#include <math.h>", "#include <stdint.h>",
                                "#include <string.h>"), line
print(gens["graph"].layout["inputs"])

# %% [markdown]
# ## Compile and load back
# `gen.compile` compiles each file (blocks with the in-process block flags, the rest with
# `codegen.DEFAULT_FLAGS[backend]`) and links one shared library; `casadi.external` loads it.

# %%
loaded = {}
for kernel, gen in gens.items():
    t = time.perf_counter()
    so = gen.compile(work / kernel / f"{gen.name}.so")
    t_cc = time.perf_counter() - t
    loaded[kernel] = ca.external(gen.name, str(so))
    print(f"{kernel}: compiled in {t_cc:.1f} s -> {so.name}")

# %% [markdown]
# ## Same numbers
# Compared with the in-process Function the code was generated from (same graph, same
# kernel): agreement to 1e-10 relative (in fact bit for bit at these flags).

# %%
inproc = {k: ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=nc, H=H, backend=k,
                               horizon_mode="call", alpha=0.3)
          for k in gens}
rows = []
for kernel, F in loaded.items():
    obj = inproc[kernel]
    for k in range(3):
        th = obj.initial_params() + 0.2 * k * rng.standard_normal(obj.n_params)
        J, g = obj.value_and_grad(th)
        Jc, gc = F(th, *obj.data_args())
        dJ = abs(float(Jc) - J) / abs(J)
        dg = np.linalg.norm(np.array(gc).ravel() - g) / np.linalg.norm(g)
        rows.append([kernel, k, J, dJ, dg])
        assert dJ <= 1e-10 and dg <= 1e-10
table(["backend", "theta", "J", "rel dJ", "rel dgrad"], rows)

# %% [markdown]
# `CompiledObjective` wraps this for the optimiser: same `value_and_grad` / `n_params` /
# `initial_params` as `Objective`, compiled once per shape and cached on disk in
# `native.cache_dir()`, so a second objective with the same shapes only loads the library.

# %%
obj = inproc["compiled"]
co = codegen.CompiledObjective(obj, backend="compiled")
t = time.perf_counter()
co2 = codegen.CompiledObjective(obj, backend="compiled")
assert co2.function is co.function and time.perf_counter() - t < 5
print(f"cached library: {co.library}")

# %% [markdown]
# ## Timing
# J + gradient, best of a few calls, against the in-process graphs (the default in-process
# objective inlines the horizon and uses the compiled kernel). See bench/bench_codegen.py
# for the full table at N = 200 and 400 with -O1/-O3 and -ffast-math.

# %%
th = obj.initial_params()
default = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=nc, H=H, alpha=0.3)
times = [["in-process default", 1e3 * best_time(lambda: default.value_and_grad(th))]]
for kernel, F in loaded.items():
    o = inproc[kernel]
    d = o.data_args()
    times.append([f"in-process {kernel}", 1e3 * best_time(lambda o=o: o.value_and_grad(th))])
    times.append([f"C {kernel}", 1e3 * best_time(lambda F=F, d=d: F(th, *d))])
table(["variant", "J+grad ms"], times, fmt="{:>20}")

fig, ax = plt.subplots(figsize=(7.5, 2.6))
labels, ms = [r[0] for r in times][::-1], [r[1] for r in times][::-1]
ax.barh(labels, ms, color=["tab:orange" if k.startswith("C ") else "tab:blue" for k in labels])
ax.set(xlabel="J + gradient (ms, best of several calls)",
       title=f"cart pole, N = {N}, H = {H}: in process (blue), generated C (orange)")
ax.title.set_fontsize(10)
fig.tight_layout()
show(fig, "04_timing.png")

# %% [markdown]
# ## The policy as C
# `policy_source` writes `void aepilco_policy(const double x[4], double u[1])` with the
# parameters as constant tables: sin/cos augmentation, RBF network, squashing; <math.h> only.
# (For a run folder: `aepilco_sym.runs.load_run_policy(run_dir)`; notebook 5 does that.)

# %%
p = CARTPOLE
pol = RBFPolicy.for_problem(p, nc)
x_c = rng.normal(0.0, [1, 2, 2, 2], size=(nc, 4))
theta_pol = pol.pack(p.augment(x_c)[:, list(p.policy_idx)], 0.1 * rng.standard_normal((nc, 1)),
                     default_log_lengthscales(p))
src, hdr = codegen.policy_source(p, pol, theta_pol, "aepilco_policy")
(work / "aepilco_policy.c").write_text(src)
(work / "aepilco_policy.h").write_text(hdr)
print(src[:src.index("static const double ell")])
so = codegen.compile_policy(work / "aepilco_policy.c")
cpol = codegen.CPolicy(so, "aepilco_policy", p.n_state, p.n_actions)
Xs = rng.normal(0, 2.0, size=(500, 4))
u_c, u_py = cpol.evaluate(Xs), actions(p, pol, theta_pol, Xs)
err = np.max(np.abs(u_c - u_py))
print(f"max |u_C - u_Python| on 500 states: {err:.2e} (|u| up to {np.abs(u_py).max():.2f})")
assert err <= 1e-12 * np.max(codegen.policy_rounding_scale(p, pol, theta_pol, Xs))
assert codegen.check_policy(so, "aepilco_policy", p, pol, theta_pol) < 1e-12
x0 = np.zeros(4)
t_c = best_time(lambda: cpol(x0), 20)
print(f"one policy call through ctypes: {1e6 * t_c:.1f} us")

# %%
print(f"notebook 4 done in {time.perf_counter() - t_start:.1f} s")
