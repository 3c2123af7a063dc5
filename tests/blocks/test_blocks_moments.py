"""Moment blocks three ways: S = 0 vs the plain prediction, Monte Carlo, Gauss-Hermite."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from aepilco_sym.blocks.cost import saturating_cost_function
from aepilco_sym.blocks.gp_moments import gp_moments_function
from aepilco_sym.blocks.squash import squash_function
from aepilco_sym.blocks.trig import trig_function

from conftest import random_cov, random_gp

NMC = 200_000


def _np(*xs):
    return [np.array(x) for x in xs]


def _mc_check(samples_x, samples_y, M, S, C, Sx, extra_var=None, z=5.0):
    """Mean, covariance and Cov[x, y] = Sx C of y within z standard errors."""
    n = len(samples_y)
    M, S, C = np.ravel(M), np.atleast_2d(S), np.atleast_2d(C)
    ym = samples_y.mean(0)
    se_m = samples_y.std(0) / np.sqrt(n)
    assert np.all(np.abs(ym - M) < z * se_m + 1e-12), (ym, M)
    yc = samples_y - ym
    cov = yc.T @ yc / (n - 1)
    if extra_var is not None:
        cov = cov + np.diag(extra_var)
    se_c = np.sqrt((yc[:, :, None] ** 2 * yc[:, None, :] ** 2).mean(0) / n) + 1e-12
    assert np.all(np.abs(cov - S) < z * se_c + 1e-9), (cov, S)
    xc = samples_x - samples_x.mean(0)
    xy = xc.T @ yc / (n - 1)
    se_xy = np.sqrt((xc[:, :, None] ** 2 * yc[:, None, :] ** 2).mean(0) / n) + 1e-12
    assert np.all(np.abs(xy - Sx @ C) < z * se_xy), (xy, Sx @ C)


def _psd_sym(S):
    S = np.atleast_2d(S)
    assert np.allclose(S, S.T, atol=1e-14)
    assert np.linalg.eigvalsh(S).min() > -1e-12


def test_trig_mc_and_deterministic():
    rng = np.random.default_rng(1)
    D, idx = 4, (1, 3)
    m, S = rng.standard_normal(D), random_cov(rng, D, 0.5)
    M, Sy, C = _np(*trig_function(D, idx)(m, S))
    _psd_sym(Sy)
    x = rng.multivariate_normal(m, S, NMC)
    y = np.column_stack([f(x[:, i]) for i in idx for f in (np.sin, np.cos)])
    _mc_check(x, y, M, Sy, C, S)
    M0, S0, C0 = _np(*trig_function(D, idx)(m, np.zeros((D, D))))
    assert np.allclose(M0.ravel(), [f(m[i]) for i in idx for f in (np.sin, np.cos)])
    assert np.allclose(S0, 0)
    assert np.isclose(C0[1, 0], np.cos(m[1])) and np.isclose(C0[3, 3], -np.sin(m[3]))


def test_squash_mc_gh_and_deterministic():
    rng = np.random.default_rng(2)
    umax = (2.0, 5.0)
    m, S = rng.standard_normal(2), random_cov(rng, 2, 0.6)
    M, Sy, C = _np(*squash_function(umax)(m, S))
    _psd_sym(Sy)
    sq = lambda v: np.asarray(umax) * (9 * np.sin(v) + np.sin(3 * v)) / 8
    x = rng.multivariate_normal(m, S, NMC)
    _mc_check(x, sq(x), M, Sy, C, S)
    # Gauss-Hermite (tensor product, 60 points per dimension): tight tolerance
    t, w = np.polynomial.hermite_e.hermegauss(60)
    L = np.linalg.cholesky(S)
    pts = np.array(list(itertools.product(t, t))) @ L.T + m
    ww = np.prod(np.array(list(itertools.product(w, w))), 1) / (2 * np.pi)
    y = sq(pts)
    Mq = ww @ y
    Sq = (y - Mq).T @ ((y - Mq) * ww[:, None])
    Cq = np.linalg.solve(S, (pts - m).T @ ((y - Mq) * ww[:, None]))
    assert np.allclose(M.ravel(), Mq, atol=1e-10)
    assert np.allclose(Sy, Sq, atol=1e-10)
    assert np.allclose(C, Cq, atol=1e-9)
    M0, S0, _ = _np(*squash_function(umax)(m, np.zeros((2, 2))))
    assert np.allclose(M0.ravel(), sq(m)) and np.allclose(S0, 0)


@pytest.mark.parametrize("latent", [True, False])
def test_gp_moments_mc_and_deterministic(latent):
    rng = np.random.default_rng(3)
    gp = random_gp(rng, N=30, D=3, E=2)
    f = gp_moments_function(gp.N, gp.D, gp.E, latent)
    extra = [gp.iK_stacked()] if latent else []
    m, S = 0.3 * rng.standard_normal(3), random_cov(rng, 3, 0.4)
    M, Sy, C = _np(*f(m, S, gp.X, gp.beta, gp.hyp, *extra))
    _psd_sym(Sy)
    x = rng.multivariate_normal(m, S, NMC)
    mu, var = gp.predict(x)
    jitter = 0.0 if latent else 1e-6
    if latent:  # Var[f] = Var[mu(x)] + E[var(x)]
        _mc_check(x, mu, M, Sy - np.diag(var.mean(0)), C, S)
    else:
        _mc_check(x, mu, M, Sy - jitter * np.eye(2), C, S)
    # S = 0: the plain prediction (latent variance, or jitter only), C = d mu/dx
    M0, S0, C0 = _np(*f(m, np.zeros((3, 3)), gp.X, gp.beta, gp.hyp, *extra))
    mu0, var0 = gp.predict(m[None])
    assert np.allclose(M0.ravel(), mu0.ravel(), atol=1e-12)
    want = np.diag(var0.ravel()) if latent else jitter * np.eye(2)
    assert np.allclose(S0, want, atol=1e-10)
    h = 1e-6
    J = np.column_stack([(gp.predict((m + h * e)[None])[0] - gp.predict((m - h * e)[None])[0])
                         .ravel() / (2 * h) for e in np.eye(3)]).T
    assert np.allclose(C0, J, atol=1e-7)


def test_gp_moments_gauss_hermite_1d():
    rng = np.random.default_rng(4)
    gp = random_gp(rng, N=15, D=1, E=2)
    f = gp_moments_function(gp.N, 1, 2, True)
    m, S = np.array([0.2]), np.array([[0.5]])
    M, Sy, C = _np(*f(m, S, gp.X, gp.beta, gp.hyp, gp.iK_stacked()))
    t, w = np.polynomial.hermite_e.hermegauss(80)
    w = w / w.sum()
    x = m + np.sqrt(S[0, 0]) * t
    mu, var = gp.predict(x[:, None])
    Mq = w @ mu
    Sq = (mu - Mq).T @ ((mu - Mq) * w[:, None]) + np.diag(w @ var)
    Cq = ((x - m) * w) @ (mu - Mq) / S[0, 0]
    assert np.allclose(M.ravel(), Mq, atol=1e-11)
    assert np.allclose(Sy, Sq, atol=1e-11)
    assert np.allclose(C.ravel(), Cq, atol=1e-10)


def test_saturating_cost_mc_two_widths():
    rng = np.random.default_rng(5)
    D, widths = 3, (0.5, 1.0)
    Cc = rng.standard_normal((2, D))
    z, m, S = rng.standard_normal(D), rng.standard_normal(D) * 0.3, random_cov(rng, D, 0.4)
    Ec, Vc, C = _np(*saturating_cost_function(D, 2, widths)(m, S, Cc, z))
    x = rng.multivariate_normal(m, S, NMC)
    d2 = np.sum(((x - z) @ Cc.T) ** 2, 1)
    c = np.mean([1 - np.exp(-d2 / (2 * w * w)) for w in widths], 0)
    _mc_check(x, c[:, None], Ec, Vc, C, S)
    E0, V0, _ = _np(*saturating_cost_function(D, 2, widths)(m, np.zeros((D, D)), Cc, z))
    d2m = np.sum(((m - z) @ Cc.T) ** 2)
    assert np.isclose(E0.item(), np.mean([1 - np.exp(-d2m / (2 * w * w)) for w in widths]))
    assert abs(V0.item()) < 1e-12


def test_linear_policy_moments_mc():
    """Linear policy u = squash(W x + b): exact moments against Monte Carlo."""
    import casadi as ca

    from aepilco_sym.policy import LinearPolicy

    rng = np.random.default_rng(6)
    pol = LinearPolicy(P=3, U=2, u_max=(2.0, 4.0))
    theta = rng.standard_normal(pol.n_params)
    m, S = rng.standard_normal(3) * 0.3, random_cov(rng, 3, 0.4)
    ms, Ss, th = ca.MX.sym("m", 3), ca.MX.sym("S", 3, 3), ca.MX.sym("th", pol.n_params)
    f = ca.Function("f", [ms, Ss, th], list(pol.moments(ms, Ss, pol.prepare(th))))
    M, Sy, C = _np(*f(m, S, theta))
    W, b = pol.split(theta)
    x = rng.multivariate_normal(m, S, NMC)
    v = x @ W.T + b
    u = np.asarray(pol.u_max) * (9 * np.sin(v) + np.sin(3 * v)) / 8
    _mc_check(x, u, M, Sy, C, S)
