"""Code generation of a learned policy: generated C vs the Python policy."""

from __future__ import annotations

import re

import numpy as np
import pytest

from aepilco_sym import cli, codegen, native
from aepilco_sym.learning import LearnerConfig, TrialRecord
from aepilco_sym.policy import LinearPolicy, RBFPolicy, actions, default_log_lengthscales
from aepilco_sym.problems import CARTPOLE, PENDUBOT
from aepilco_sym.runs import folder, load_run_policy


def run_cli(args):
    try:
        return cli.main(args)
    except SystemExit as exc:
        return exc.code


pytestmark = pytest.mark.skipif(native.compiler() is None, reason="no C compiler")


def fake_run(path, theta, nc):
    """A run folder with one controlled trial whose policy is theta (no learning)."""
    cfg = LearnerConfig(trials=1, n_centres=nc)
    folder.open_run(path, CARTPOLE, cfg)
    nan = np.full(40, np.nan)
    for k, th in ((0, None), (1, theta)):
        rec = TrialRecord(k, 0, 0.0, 0.0, 0.0, 0.0, "x", 0, 0, 0.0, 0.0, nan, nan, nan,
                          np.zeros(4), False, [], None, None, th)
        folder.save_trial(path, rec)


def make_theta(pol, p, rng, spread):
    """RBF parameters: centres from states N(0, spread^2), targets 3 N(0, 1) (beyond u_max)."""
    x = rng.normal(0.0, spread, size=(pol.nc, p.n_state))
    theta = pol.pack(p.augment(x)[:, list(p.policy_idx)], 0.1 * rng.standard_normal((pol.nc, 1)),
                     default_log_lengthscales(p))
    theta[pol.nc * pol.P:pol.nc * (pol.P + pol.U)] = 3 * rng.standard_normal(pol.nc * pol.U)
    return theta


@pytest.fixture(scope="module", params=["spread", "clustered"])
def policy_run(request, tmp_path_factory):
    """spread: centres far apart (well-conditioned weights, |beta| ~ 10); clustered: centres
    from x0 ~ N(0, 0.1^2) like the learner's start (|beta| ~ 1e4, heavy cancellation)."""
    p = CARTPOLE
    nc = 20
    pol = RBFPolicy.for_problem(p, nc)
    rng = np.random.default_rng(3)
    theta = make_theta(pol, p, rng, np.array([1.0, 2, 2, 2]) if request.param == "spread"
                       else 0.1)
    d = tmp_path_factory.mktemp("run")
    fake_run(d, theta, nc)
    return d, p, pol, theta


def test_generated_policy_reproduces_python_policy(policy_run, tmp_path):
    run_dir, p, pol, theta = policy_run
    rp = load_run_policy(run_dir)
    assert rp.problem == p and rp.policy == pol and np.array_equal(rp.theta, theta)
    c_file, h_file = codegen.write_policy(p, pol, theta, tmp_path, name="cp_policy")
    src = c_file.read_text()
    assert set(re.findall(r"#include\s*<([^>]+)>", src)) == {"math.h"}
    assert "void cp_policy(const double x[CP_POLICY_NX]" in h_file.read_text()
    so = codegen.compile_policy(c_file)
    cpol = codegen.CPolicy(so, "cp_policy", p.n_state, p.n_actions)
    rng = np.random.default_rng(7)
    X = np.vstack([rng.normal(p.m0, 0.1, size=(100, 4)), rng.normal(p.m0, 3.0, size=(200, 4)),
                   rng.uniform(-20, 20, size=(50, 4))])
    ref = actions(p, pol, theta, X)
    u = cpol.evaluate(X)
    assert u.shape == ref.shape == (len(X), 1)
    scale = codegen.policy_rounding_scale(p, pol, theta, X)
    assert np.all(np.abs(u - ref)[:, 0] <= 1e-12 * scale)
    if np.max(np.abs(pol.weights(theta))) < 100:  # the well-conditioned case
        assert np.max(scale) < 1e3 and np.max(np.abs(u - ref)) <= 1e-12 * np.max(p.u_max)
    assert np.ptp(ref) > 1.0  # the policy is not constant, so the comparison means something
    # the learner's own call path (augment, then policy inputs) agrees as well
    x = X[3]
    assert np.allclose(cpol(x), pol.evaluate(theta, p.augment(x)[list(p.policy_idx)])[0],
                       rtol=0, atol=1e-12 * scale[3])
    # a slightly different policy is detected at this tolerance
    th2 = theta.copy()
    th2[0] += 1e-6
    diff = np.abs(actions(p, pol, th2, X) - u)[:, 0]
    assert np.any(diff > 1e-12 * scale)


def test_codegen_policy_command(policy_run, tmp_path, capsys):
    run_dir, *_ = policy_run
    out = tmp_path / "out"
    assert run_cli(["codegen", "policy", str(run_dir), "--out", str(out),
                         "--compile"]) == 0
    assert (out / "aepilco_policy.so").exists()
    assert "rounding scale" in capsys.readouterr().out
    so = out / "aepilco_policy.so"
    p, pol, theta = policy_run[1:]
    assert codegen.check_policy(so, "aepilco_policy", p, pol, theta) < 1e-12
    th2 = theta.copy()
    th2[-1] += 1e-7  # a length-scale: the check sees a policy that is not the compiled one
    assert codegen.check_policy(so, "aepilco_policy", p, pol, th2) > 1e-12
    assert run_cli(["codegen", "policy", str(tmp_path / "nowhere")]) == 2
    assert run_cli(["codegen", "policy", str(run_dir), "--trial", "7"]) == 2
    assert run_cli(["codegen", "policy", str(run_dir), "--name", "1bad"]) == 2


def test_generated_linear_policy_reproduces_python_policy(tmp_path):
    p = PENDUBOT  # two angles: four sin/cos inputs
    pol = LinearPolicy.for_problem(p)
    theta = np.random.default_rng(4).standard_normal(pol.n_params)
    c_file, _ = codegen.write_policy(p, pol, theta, tmp_path, name="lin")
    assert set(re.findall(r"#include\s*<([^>]+)>", c_file.read_text())) == {"math.h"}
    so = codegen.compile_policy(c_file)
    X = np.random.default_rng(8).uniform(-8, 8, size=(200, p.n_state))
    ref = actions(p, pol, theta, X)
    u = codegen.CPolicy(so, "lin", p.n_state, p.n_actions).evaluate(X)
    scale = codegen.policy_rounding_scale(p, pol, theta, X)
    assert np.ptp(ref) > 1.0 and np.max(scale) < 1e3
    assert np.all(np.abs(u - ref)[:, 0] <= 1e-12 * scale)
    assert codegen.check_policy(so, "lin", p, pol, theta) < 1e-12
    th2 = theta.copy()
    th2[-1] += 1e-9  # the offset b
    assert codegen.check_policy(so, "lin", p, pol, th2) > 1e-12
