"""CasADi derivatives against central finite differences, for every block and for J."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import aepilco_sym as ae
from aepilco_sym.blocks.cost import saturating_cost_function
from aepilco_sym.blocks.gp_moments import gp_moments_function
from aepilco_sym.blocks.squash import squash_function
from aepilco_sym.blocks.trig import trig_function
from aepilco_sym.problems import CARTPOLE

from conftest import central_fd, random_cov, random_gp, rel_err
from reference.synthetic import cartpole_gp_data

RTOL = 1e-6


def _scalarise(f, D, extra, rng):
    """g(m, S) = sum of random weights * every output of f(m, S, *extra); AD gradient Function."""
    m, S = ca.MX.sym("m", D), ca.MX.sym("S", D, D)
    outs = f(m, S, *extra)
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    g = sum(ca.sum1(ca.sum2(ca.DM(rng.standard_normal(o.shape)) * o)) for o in outs)
    return ca.Function("g", [m, S], [g, ca.gradient(g, m), ca.gradient(g, S)])


BLOCKS = {
    "trig": lambda rng: (trig_function(4, (0, 2)), 4, []),
    "squash": lambda rng: (squash_function((3.0, 1.5)), 2, []),
    "gp_latent": lambda rng: (lambda g: (gp_moments_function(g.N, g.D, g.E, True), g.D,
                                         [g.X, g.beta, g.hyp, g.iK_stacked()]))(
        random_gp(rng, N=12, D=3, E=2)),
    "gp_mean": lambda rng: (lambda g: (gp_moments_function(g.N, g.D, g.E, False), g.D,
                                       [g.X, g.beta, g.hyp]))(random_gp(rng, N=12, D=3, E=2)),
    "cost": lambda rng: (saturating_cost_function(3, 2, (0.5, 0.9)), 3,
                         [rng.standard_normal((2, 3)), rng.standard_normal(3)]),
}


@pytest.mark.parametrize("name", sorted(BLOCKS))
def test_block_gradients_fd(name):
    rng = np.random.default_rng(11)
    f, D, extra = BLOCKS[name](rng)
    g = _scalarise(f, D, extra, rng)
    m, S = 0.3 * rng.standard_normal(D), random_cov(rng, D, 0.4)
    _, gm, gS = g(m, S)
    fd_m = central_fd(lambda x: float(g(x, S)[0]), m)
    # S perturbed symmetrically: compare the symmetrised AD gradient
    fd_S = central_fd(lambda X: float(g(m, (X + X.T) / 2)[0]), S)
    gS = np.array(gS)
    assert rel_err(np.array(gm).ravel(), fd_m) < RTOL
    assert rel_err((gS + gS.T) / 2, fd_S) < RTOL


@pytest.fixture(scope="module")
def small_objective():
    X, Y, hyp = cartpole_gp_data(np.random.default_rng(7), 30)
    return ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=6, H=8, alpha=0.05)


def test_objective_gradient_theta_fd(small_objective):
    obj = small_objective
    th = obj.initial_params()
    J, g = obj.value_and_grad(th)
    fd = central_fd(lambda t: obj.value_and_grad(t)[0], th)
    assert np.isfinite(J)
    assert rel_err(g, fd) < RTOL


def test_objective_gradient_m0_S0_fd(small_objective):
    obj = small_objective
    data = obj.data_args()
    m0, S0 = ca.MX.sym("m0", 4), ca.MX.sym("S0", 4, 4)
    th = obj.initial_params()
    J = obj.functions.breakdown(th, m0, S0, *data[2:])[0]
    f = ca.Function("f", [m0, S0], [J, ca.gradient(J, m0), ca.gradient(J, S0)])
    m, S = obj.m0 + 0.05, obj.S0 * 1.5
    _, gm, gS = f(m, S)
    fd_m = central_fd(lambda x: float(f(x, S)[0]), m)
    fd_S = central_fd(lambda X: float(f(m, (X + X.T) / 2)[0]), S, h=1e-7)
    gS = np.array(gS)
    assert rel_err(np.array(gm).ravel(), fd_m) < RTOL
    assert rel_err((gS + gS.T) / 2, fd_S) < 1e-5


def test_exploration_closed_form_matches_ad_and_fd(small_objective):
    """Eqs 13-16 (tr(Sigma^-1 dSigma/dtheta) from the Jacobian of Sigma_t) vs AD vs FD."""
    from aepilco_sym.objective import exploration_gradient_closed_form

    obj = small_objective
    th = obj.initial_params()
    rows = exploration_gradient_closed_form(obj, th)
    theta = ca.MX.sym("theta", obj.n_params)
    LD = obj.functions.breakdown(theta, *obj.data_args())[3]
    ad = ca.Function("ad", [theta], [ca.jacobian(LD, theta), ca.sum1(LD)])
    jac = np.array(ad(th)[0])
    assert rows.shape == jac.shape == (obj.H, obj.n_params)
    assert rel_err(rows, jac) < 1e-8
    fd = central_fd(lambda t: float(ad(t)[1]), th)
    assert rel_err(rows.sum(0), fd) < RTOL
