"""Code generation of the objective: compiled C objective vs the in-process one."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest

import aepilco_sym as ae
from aepilco_sym import codegen, native
from aepilco_sym.problems import CARTPOLE

from reference.synthetic import cartpole_gp_data

pytestmark = pytest.mark.skipif(native.compiler() is None, reason="no C compiler")

SMALL = {"n_centres": 6, "H": 8}
N_SMALL = 30
#: Libraries a generated objective may need (libmvec: glibc's vector libm, via -lm).
ALLOWED_NEEDED = {"libm.so.6", "libc.so.6", "libmvec.so.1"}


def rel(a, b) -> float:
    a, b = np.ravel(a), np.ravel(b)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def small_objective(seed=0, backend="graph", horizon_mode="call", **kw):
    rng = np.random.default_rng(seed)
    X, Y, hyp = cartpole_gp_data(rng, N_SMALL, angle_range=4.0)
    return ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, backend=backend,
                             horizon_mode=horizon_mode, alpha=0.3, seed=seed, **SMALL, **kw)


def thetas(obj, k=3, seed=1):
    rng = np.random.default_rng(seed)
    th0 = obj.initial_params()
    return [th0] + [th0 + 0.2 * rng.standard_normal(th0.shape) for _ in range(k - 1)]


@pytest.mark.parametrize("backend, inproc", [("graph", "graph"), ("compiled", "compiled")])
def test_compiled_objective_matches_in_process(backend, inproc):
    obj = small_objective(backend=inproc)
    co = codegen.CompiledObjective(obj, backend=backend)
    assert co.n_params == obj.n_params and co.H == obj.H
    np.testing.assert_array_equal(co.initial_params(), obj.initial_params())
    assert co.library.parent == native.cache_dir() and co.library.exists()
    assert f"N{N_SMALL}_H{SMALL['H']}_nc{SMALL['n_centres']}_{backend}" in co.library.name
    for th in thetas(obj):
        J, g = obj.value_and_grad(th)
        Jc, gc = co.value_and_grad(th)
        assert abs(Jc - J) <= 1e-10 * abs(J)
        assert rel(gc, g) <= 1e-10
        assert np.linalg.norm(g) > 0
    # the default in-process objective (inline horizon) agrees to round-off as well
    inline = small_objective(backend=inproc, horizon_mode="inline")
    J, g = inline.value_and_grad(th)
    Jc, gc = co.value_and_grad(th)
    assert abs(Jc - J) <= 1e-10 * abs(J) and rel(gc, g) <= 1e-8
    # everything else is the wrapped objective's (what the learner uses besides J and dJ)
    assert co.policy is obj.policy
    assert co.breakdown(th)["J"] == pytest.approx(J, rel=1e-10)


def test_compiled_objective_reused_per_shape_and_data_are_inputs():
    # in-process on the same block as the generated C: the comparison is of the data's path,
    # not of libm's exp against the block's (tests/native compares those)
    a = codegen.CompiledObjective(small_objective(seed=0, backend="compiled"))
    b_obj = small_objective(seed=5, backend="compiled")  # other data, same shapes
    b = codegen.CompiledObjective(b_obj)
    assert b.function is a.function  # compiled once per shape
    th = b_obj.initial_params()
    J, g = b_obj.value_and_grad(th)
    Jb, gb = b.value_and_grad(th)
    assert abs(Jb - J) <= 1e-10 * abs(J) and rel(gb, g) <= 1e-10
    Ja, _ = a.value_and_grad(th)
    assert abs(Ja - Jb) > 1e-6 * abs(Jb)  # a's data really differ, so the check can fail


def test_compiled_objective_averages_over_the_start_mixture():
    obj = small_objective(backend="compiled", start_mixture=0.5)
    co = codegen.CompiledObjective(obj)  # the shapes of the test above: no new compile
    assert len(co.start_data()) == 2 * 4 + 1
    for th in thetas(obj, k=2):
        J, g = obj.value_and_grad(th)
        Jc, gc = co.value_and_grad(th)
        assert abs(Jc - J) <= 1e-10 * abs(J) and rel(gc, g) <= 1e-10
    one = codegen.CompiledObjective(small_objective(backend="compiled"))
    assert abs(one.value_and_grad(th)[0] - Jc) > 1e-6 * abs(Jc)  # the mixture is used


def test_literal_sign_is_read_off_the_objective():
    for lit in (False, True):
        obj = small_objective(literal_sign=lit)
        assert codegen.infer_literal_sign(obj) is lit
    obj = small_objective(literal_sign=True)
    co = codegen.CompiledObjective(obj)
    th = obj.initial_params()
    J, _ = obj.value_and_grad(th)
    assert co.literal_sign and abs(co.value(th) - J) <= 1e-10 * abs(J)
    default = codegen.CompiledObjective(small_objective())
    assert abs(default.value(th) - J) > 1e-3  # the sign matters, so the check can fail


@pytest.mark.parametrize("backend", ["graph", "compiled"])
def test_noisy_input_objective_is_generated_as_it_runs_in_process(backend):
    obj = small_objective(backend=backend, noisy_input=True)
    co = codegen.CompiledObjective(obj, backend=backend)
    assert co.library.name.startswith(f"aepilco_obj_cartpole_N{N_SMALL}_H8_nc6_{backend}_noisy")
    plain = codegen.CompiledObjective(small_objective(backend=backend), backend=backend)
    for th in thetas(obj):
        J, g = obj.value_and_grad(th)
        Jc, gc = co.value_and_grad(th)
        assert abs(Jc - J) <= 1e-10 * abs(J) and rel(gc, g) <= 1e-10
        # the noise enters: the plain generated objective differs, so the check can fail
        assert abs(plain.value(th) - J) > 1e-6 * abs(J)
    gen = codegen.generate_objective(CARTPOLE, N_SMALL, n_centres=6, H=8, backend=backend,
                                     noisy_input=True)
    assert gen.layout["noisy_input"] is True and gen.name.endswith("_noisy")


def _needed(so) -> set[str]:
    out = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True).stdout
    return set(re.findall(r"Shared library: \[([^\]]+)\]", out))


@pytest.mark.skipif(shutil.which("readelf") is None, reason="no readelf")
def test_generated_objective_is_self_contained():
    for backend in ("graph", "compiled"):
        gen = codegen.generate_objective(CARTPOLE, N_SMALL, n_centres=6, H=8, backend=backend)
        incs = set()
        for src in gen.sources():
            incs |= set(re.findall(r"#include\s*<([^>]+)>", src.text))
        assert incs <= {"math.h", "stdint.h", "string.h"}, incs  # C99 headers, no library
        co = codegen.CompiledObjective(small_objective(backend="compiled"), backend=backend)
        assert _needed(co.library) <= ALLOWED_NEEDED
