"""The policy acting on noisy observations (noisy_input): Monte Carlo, numpy reference, FD."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import aepilco_sym as ae
from aepilco_sym.native import compiler
from aepilco_sym.objective.propagate import policy_joint
from aepilco_sym.policy import LinearPolicy
from aepilco_sym.problems import CARTPOLE

from conftest import central_fd, random_cov, rel_err
from reference import numpy_ref
from reference.synthetic import cartpole_gp_data


def _joint(m, S, theta, log_sn, noisy):
    """policy_joint of the cart pole's linear policy as numbers: mean (7,), cov (7, 7)."""
    pol = LinearPolicy.for_problem(CARTPOLE)
    th, mm, SS, ls = (ca.MX.sym(n, *s) for n, s in (("th", (pol.n_params, 1)), ("m", (4, 1)),
                                                     ("S", (4, 4)), ("ls", (4, 1))))
    M, C = policy_joint(mm, SS, pol.prepare(th), ls, CARTPOLE, pol, noisy_input=noisy)
    out = ca.Function("joint", [th, mm, SS, ls], [M, C])(theta, m, S, log_sn)
    return np.array(out[0]).ravel(), np.array(out[1])


def test_the_action_moments_match_monte_carlo_of_the_policy_on_noisy_observations():
    """u = pi(x + e), x ~ N(m, S), e ~ N(0, sn^2 / 2): a linear policy on the state entries
    only (zero weights on sin, cos), so every moment of the joint is exact; the noise-free
    joint misses the spread the noise adds, by far more than the sampling error."""
    rng = np.random.default_rng(5)
    m, S = np.array([0.1, -0.2, 0.3, 0.5]), random_cov(rng, 4, 0.25)
    log_sn = np.log([0.5, 0.4, 0.6, 0.3])
    W = np.zeros((1, 5))
    W[0, :3] = [0.8, -0.5, 0.6]  # inputs [x, xd, thd, sin th, cos th]
    theta = np.concatenate([W.ravel(), [0.1]])
    M, C = _joint(m, S, theta, log_sn, True)
    M0, C0 = _joint(m, S, theta, log_sn, False)

    n = 400_000
    x = rng.multivariate_normal(m, S, n)
    obs = x + rng.standard_normal((n, 4)) * np.exp(log_sn) / np.sqrt(2)
    u = LinearPolicy.for_problem(CARTPOLE).evaluate(theta, np.column_stack(
        [obs[:, :3], np.sin(obs[:, 3]), np.cos(obs[:, 3])]))[:, 0]
    se_mean, se_var = u.std() / np.sqrt(n), u.var() * np.sqrt(2 / n)
    assert abs(M[6] - u.mean()) < 5 * se_mean
    assert abs(C[6, 6] - u.var()) < 6 * se_var
    cov_xu = ((x - x.mean(0)) * (u - u.mean())[:, None]).mean(0)
    se_cov = np.sqrt(np.diag(S) * u.var() / n)
    assert np.all(np.abs(C[:4, 6] - cov_xu) < 5 * se_cov)
    assert abs(C0[6, 6] - u.var()) > 50 * se_var  # the test sees the noise
    # the state block is the latent one either way
    np.testing.assert_allclose(C[:6, :6], C0[:6, :6], rtol=1e-14, atol=0)


@pytest.fixture(scope="module")
def data():
    X, Y, hyp = cartpole_gp_data(np.random.default_rng(3), 40)
    hyp[-1] = np.log([0.05, 0.08, 0.1, 0.04])  # noise large enough to move J visibly
    return X, Y, hyp


def test_the_objective_matches_the_numpy_reference_and_differs_from_noise_free(data):
    X, Y, hyp = data
    obj = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=8, H=10,
                            backend="graph", noisy_input=True)
    th = obj.initial_params()
    b = obj.breakdown(th)
    gp = {"X": obj.gp.X, "beta": obj.gp.beta, "iK": obj.gp.iK, "hyp": obj.gp.hyp}
    ref = numpy_ref.rollout_cost(th, CARTPOLE, gp, H=10, n_centres=8, noisy_input=True)
    plain = numpy_ref.rollout_cost(th, CARTPOLE, gp, H=10, n_centres=8)
    assert np.allclose(b["M"], ref["M"], rtol=1e-8, atol=1e-10)
    assert np.allclose(b["Sigma"], ref["Sigma"], rtol=1e-8, atol=1e-14)
    assert abs(b["J"] - ref["J"]) < 1e-8 * abs(ref["J"])
    # the noise reaches the predicted states (the initial policy is weak, so J moves little)
    moved = np.abs(ref["Sigma"] - plain["Sigma"]).max() / np.abs(plain["Sigma"]).max()
    assert moved > 1e-3


@pytest.mark.parametrize("backend", ["graph", "compiled"])
def test_the_gradient_matches_finite_differences(data, backend):
    if backend == "compiled" and compiler() is None:
        pytest.skip("no C compiler")
    X, Y, hyp = data
    obj = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=6, H=8, backend=backend,
                            noisy_input=True)
    th = obj.initial_params()
    J, g = obj.value_and_grad(th)
    assert np.isfinite(J)
    assert rel_err(g, central_fd(lambda t: obj.value_and_grad(t)[0], th)) < 1e-6
