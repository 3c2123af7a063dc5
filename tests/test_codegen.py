"""Code generation: compiled objective vs in-process, generated policy C vs RBFPolicy."""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import numpy as np
import pytest

import aepilco_sym as ae
from aepilco_sym import ckernel, codegen, runio
from aepilco_sym.learner import LearnerConfig, TrialRecord
from aepilco_sym.policy import RBFPolicy
from aepilco_sym.problems import get_problem
from aepilco_sym.synthetic import cartpole_gp_data

pytestmark = pytest.mark.skipif(ckernel.compiler() is None, reason="no C compiler")

SMALL = {"n_centres": 6, "H": 8}
N_SMALL = 30
#: Libraries a generated objective may need (libmvec: glibc's vector libm, via -lm).
ALLOWED_NEEDED = {"libm.so.6", "libc.so.6", "libmvec.so.1"}


def rel(a, b) -> float:
    a, b = np.ravel(a), np.ravel(b)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def small_objective(seed=0, kernel="graph", horizon_mode="call", **kw):
    rng = np.random.default_rng(seed)
    X, Y, hyp = cartpole_gp_data(rng, N_SMALL, angle_range=4.0)
    return ae.make_objective("cartpole", X, Y, log_hyp=hyp, kernel=kernel,
                             horizon_mode=horizon_mode, alpha=0.3, seed=seed, **SMALL, **kw)


def thetas(obj, k=3, seed=1):
    rng = np.random.default_rng(seed)
    th0 = obj.initial_params()
    return [th0] + [th0 + 0.2 * rng.standard_normal(th0.shape) for _ in range(k - 1)]


@pytest.mark.parametrize("kernel, inproc", [("graph", "graph"), ("block", "compiled")])
def test_compiled_objective_matches_in_process(kernel, inproc):
    obj = small_objective(kernel=inproc)
    co = codegen.CompiledObjective(obj, kernel=kernel)
    assert co.n_params == obj.n_params and co.H == obj.H
    np.testing.assert_array_equal(co.initial_params(), obj.initial_params())
    assert co.library.parent == ckernel.cache_dir() and co.library.exists()
    assert f"N{N_SMALL}_H{SMALL['H']}_nc{SMALL['n_centres']}_{kernel}" in co.library.name
    for th in thetas(obj):
        J, g = obj.value_and_grad(th)
        Jc, gc = co.value_and_grad(th)
        assert abs(Jc - J) <= 1e-10 * abs(J)
        assert rel(gc, g) <= 1e-10
        assert np.linalg.norm(g) > 0
    # the default in-process objective (inline horizon) agrees to round-off as well
    inline = small_objective(kernel=inproc, horizon_mode="inline")
    J, g = inline.value_and_grad(th)
    Jc, gc = co.value_and_grad(th)
    assert abs(Jc - J) <= 1e-10 * abs(J) and rel(gc, g) <= 1e-8
    # everything else is the wrapped objective's (what the learner uses besides J and dJ)
    assert co.policy is obj.policy
    assert co.breakdown(th)["J"] == pytest.approx(J, rel=1e-10)


def test_compiled_objective_reused_per_shape_and_data_are_inputs():
    a = codegen.CompiledObjective(small_objective(seed=0))
    b_obj = small_objective(seed=5)  # other data, same shapes
    b = codegen.CompiledObjective(b_obj)
    assert b.function is a.function  # compiled once per shape
    th = b_obj.initial_params()
    J, g = b_obj.value_and_grad(th)
    Jb, gb = b.value_and_grad(th)
    assert abs(Jb - J) <= 1e-10 * abs(J) and rel(gb, g) <= 1e-10
    Ja, _ = a.value_and_grad(th)
    assert abs(Ja - Jb) > 1e-6 * abs(Jb)  # a's data really differ, so the check can fail


def test_literal_sign_is_read_off_the_objective():
    for lit in (False, True):
        obj = small_objective(literal_sign=lit)
        assert codegen._infer_literal_sign(obj) is lit
    obj = small_objective(literal_sign=True)
    co = codegen.CompiledObjective(obj)
    th = obj.initial_params()
    J, _ = obj.value_and_grad(th)
    assert co.literal_sign and abs(co.value(th) - J) <= 1e-10 * abs(J)
    default = codegen.CompiledObjective(small_objective())
    assert abs(default.value(th) - J) > 1e-3  # the sign matters, so the check can fail


def _needed(so) -> set[str]:
    out = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True).stdout
    return set(re.findall(r"Shared library: \[([^\]]+)\]", out))


@pytest.mark.skipif(shutil.which("readelf") is None, reason="no readelf")
def test_generated_objective_is_self_contained():
    for kernel in ("graph", "block"):
        gen = codegen.generate_objective("cartpole", N_SMALL, n_centres=6, H=8, kernel=kernel)
        incs = set()
        for text, _ in gen.files.values():
            incs |= set(re.findall(r"#include\s*<([^>]+)>", text))
        assert incs <= {"math.h", "string.h"}, incs
        co = codegen.CompiledObjective(small_objective(kernel="compiled"), kernel=kernel)
        assert _needed(co.library) <= ALLOWED_NEEDED


def test_codegen_objective_command(tmp_path, capsys):
    out = tmp_path / "cg"
    rc = codegen.main(["codegen", "objective", "cartpole", "--N", "20", "--n-centres", "4",
                       "--horizon", "3", "--kernel", "graph", "--out", str(out)])
    assert rc == 0
    name = "aepilco_obj_cartpole_N20_H3_nc4_graph"
    for ext in (".c", ".h", ".json"):
        assert (out / f"{name}{ext}").exists()
    lay = json.loads((out / f"{name}.json").read_text())
    assert [i["name"] for i in lay["inputs"]] == list(ae.objective.INPUT_NAMES)
    assert lay["inputs"][5]["shape"] == [20, 80]  # iK (N, N*E)
    assert lay["outputs"][1]["shape"] == [4 * 5 + 4 + 5, 1]
    assert f"int {name}(" in (out / f"{name}.c").read_text()
    assert codegen.main(["codegen", "objective", "cartpol", "--N", "20"]) == 2
    assert codegen.main(["codegen", "objective", "cartpole", "--N", "0"]) == 2
    assert "error" in capsys.readouterr().err


# ---------------------------------------------------------------------------- policy
def fake_run(path, theta, nc):
    """A run folder with one controlled trial whose policy is theta (no learning)."""
    cfg = LearnerConfig(trials=1, n_centres=nc)
    runio.open_run(path, cfg)
    nan = np.full(40, np.nan)
    for k, th in ((0, None), (1, theta)):
        rec = TrialRecord(k, 0, 0.0, 0.0, 0.0, 0.0, "x", 0, 0, 0.0, 0.0, nan, nan, nan,
                          np.zeros(4), False, [], None, None, th)
        runio.save_trial(path, rec)


def make_theta(pol, p, rng, spread):
    """RBF parameters: centres from states N(0, spread^2), targets 3 N(0, 1) (beyond u_max)."""
    x = rng.normal(0.0, spread, size=(pol.nc, p.n_state))
    theta = pol.initial_params(rng, p.augment(x)[:, list(p.policy_idx)],
                               ae.api.default_log_lengthscales(p))
    theta[pol.nc * pol.P:pol.nc * (pol.P + pol.U)] = 3 * rng.standard_normal(pol.nc * pol.U)
    return theta


@pytest.fixture(scope="module", params=["spread", "clustered"])
def policy_run(request, tmp_path_factory):
    """spread: centres far apart (well-conditioned weights, |beta| ~ 10); clustered: centres
    from x0 ~ N(0, 0.1^2) like the learner's start (|beta| ~ 1e4, heavy cancellation)."""
    p = get_problem("cartpole")
    nc = 20
    pol = RBFPolicy(p.n_policy_in, p.n_actions, nc, tuple(p.u_max))
    rng = np.random.default_rng(3)
    theta = make_theta(pol, p, rng, np.array([1.0, 2, 2, 2]) if request.param == "spread"
                       else 0.1)
    d = tmp_path_factory.mktemp("run")
    fake_run(d, theta, nc)
    return d, p, pol, theta


def test_generated_policy_reproduces_python_policy(policy_run, tmp_path):
    run_dir, p, pol, theta = policy_run
    c_file, h_file = codegen.generate_policy(run_dir, tmp_path, name="cp_policy")
    src = c_file.read_text()
    assert set(re.findall(r"#include\s*<([^>]+)>", src)) == {"math.h"}
    assert "void cp_policy(const double x[CP_POLICY_NX]" in h_file.read_text()
    so = codegen.compile_c(c_file)
    cpol = codegen.CPolicy(so, "cp_policy", p.n_state, p.n_actions)
    rng = np.random.default_rng(7)
    X = np.vstack([rng.normal(p.m0, 0.1, size=(100, 4)), rng.normal(p.m0, 3.0, size=(200, 4)),
                   rng.uniform(-20, 20, size=(50, 4))])
    ref = codegen.python_policy(p, pol, theta)(X)
    u = cpol.evaluate(X)
    assert u.shape == ref.shape == (len(X), 1)
    scale = codegen.policy_rounding_scale(p, pol, theta, X)
    assert np.all(np.abs(u - ref)[:, 0] <= 1e-12 * scale)
    if np.max(np.abs(codegen.rbf_weights(pol, theta))) < 100:  # the well-conditioned case
        assert np.max(scale) < 1e3 and np.max(np.abs(u - ref)) <= 1e-12 * np.max(p.u_max)
    assert np.ptp(ref) > 1.0  # the policy is not constant, so the comparison means something
    # the learner's own call path (augment, then policy inputs) agrees as well
    x = X[3]
    assert np.allclose(cpol(x), pol.evaluate(theta, p.augment(x)[list(p.policy_idx)])[0],
                       rtol=0, atol=1e-12 * scale[3])
    # a slightly different policy is detected at this tolerance
    th2 = theta.copy()
    th2[0] += 1e-6
    diff = np.abs(codegen.python_policy(p, pol, th2)(X) - u)[:, 0]
    assert np.any(diff > 1e-12 * scale)


def test_codegen_policy_command(policy_run, tmp_path, capsys):
    run_dir, *_ = policy_run
    out = tmp_path / "out"
    assert codegen.main(["codegen", "policy", str(run_dir), "--out", str(out),
                         "--compile"]) == 0
    assert (out / "aepilco_policy.so").exists()
    assert "rounding scale" in capsys.readouterr().out
    so = out / "aepilco_policy.so"
    p, pol, theta = policy_run[1:]
    assert codegen.check_policy(so, "aepilco_policy", p, pol, theta) < 1e-12
    th2 = theta.copy()
    th2[-1] += 1e-7  # a length-scale: the check sees a policy that is not the compiled one
    assert codegen.check_policy(so, "aepilco_policy", p, pol, th2) > 1e-12
    assert codegen.main(["codegen", "policy", str(tmp_path / "nowhere")]) == 2
    assert codegen.main(["codegen", "policy", str(run_dir), "--trial", "7"]) == 2
    assert codegen.main(["codegen", "policy", str(run_dir), "--name", "1bad"]) == 2
