"""Tests of aepilco_sym.gp (full-GP and FITC hyperparameter training)."""

import math

import numpy as np
import pytest
from scipy.optimize import OptimizeResult

from aepilco_sym.gp import (
    GPTrainSettings,
    curbs,
    fitc_neg_log_marglik,
    neg_log_marglik,
    precompute_fitc,
    precompute_full,
    predict,
    train_fitc,
    train_full,
)
from aepilco_sym.gp import full as gt

# ------------------------------------------------------------------------------------------
# helpers (independent dense reference implementations)


def rel_err(a, b):
    a = np.asarray(a, dtype=float).ravel()
    b = np.asarray(b, dtype=float).ravel()
    return np.linalg.norm(a - b) / max(np.linalg.norm(a), np.linalg.norm(b), 1e-300)


def central_fd(f, x, h=1e-5):
    x = np.asarray(x, dtype=float)
    g = np.zeros_like(x)
    for i in range(x.size):
        d = np.zeros_like(x)
        d.flat[i] = h
        g.flat[i] = (f(x + d) - f(x - d)) / (2 * h)
    return g


def k_naive(A, B, hyp_a):
    """Kernel by explicit double loop."""
    D = A.shape[1]
    ell = np.exp(hyp_a[:D])
    sf2 = np.exp(2 * hyp_a[D])
    K = np.empty((A.shape[0], B.shape[0]))
    for i in range(A.shape[0]):
        for j in range(B.shape[0]):
            K[i, j] = sf2 * math.exp(-0.5 * np.sum(((A[i] - B[j]) / ell) ** 2))
    return K


def nlml_dense(hyp_a, X, y):
    D = X.shape[1]
    Ky = k_naive(X, X, hyp_a) + np.exp(2 * hyp_a[D + 1]) * np.eye(len(y))
    _, logdet = np.linalg.slogdet(Ky)
    return 0.5 * y @ np.linalg.solve(Ky, y) + 0.5 * logdet + 0.5 * len(y) * math.log(2 * math.pi)


def fitc_dense(hyp_a, Xu, X, y, jitter):
    """Dense FITC: C = Q + Lambda; returns (nlml, function predicting mean/var)."""
    D = X.shape[1]
    sf2 = np.exp(2 * hyp_a[D])
    sn2 = np.exp(2 * hyp_a[D + 1])
    Kuu = k_naive(Xu, Xu, hyp_a) + jitter * sf2 * np.eye(len(Xu))
    Kuf = k_naive(Xu, X, hyp_a)
    Q = Kuf.T @ np.linalg.solve(Kuu, Kuf)
    C = Q + np.diag(sf2 - np.diag(Q)) + sn2 * np.eye(len(y))
    _, logdet = np.linalg.slogdet(C)
    nlml = 0.5 * y @ np.linalg.solve(C, y) + 0.5 * logdet + 0.5 * len(y) * math.log(2 * math.pi)

    def pred(Xs):
        Qsf = k_naive(Xs, Xu, hyp_a) @ np.linalg.solve(Kuu, Kuf)
        mean = Qsf @ np.linalg.solve(C, y)
        var = sf2 - np.einsum("ij,ji->i", Qsf, np.linalg.solve(C, Qsf.T))
        return mean, var

    return nlml, pred


def sin_data(rng, N, D, noise, E=1):
    X = rng.uniform(-3, 3, size=(N, D))
    F = np.column_stack([np.sin(X[:, 0]) + (0.5 * np.sin(2 * X[:, 1]) if D > 1 else 0.0)]
                        + [np.cos(X[:, -1])] * (E - 1))
    return X, F + noise * rng.standard_normal(F.shape), F


def f_true(X, E):
    D = X.shape[1]
    cols = [np.sin(X[:, 0]) + (0.5 * np.sin(2 * X[:, 1]) if D > 1 else 0.0)]
    return np.column_stack(cols + [np.cos(X[:, -1])] * (E - 1))


def penalised_value(hyp, X, Y, s=None):
    return sum(neg_log_marglik(hyp[:, a], X, Y[:, a], s)[0] for a in range(Y.shape[1]))


# ------------------------------------------------------------------------------------------
# objectives and gradients


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_full_nlml_value_and_gradient(seed):
    rng = np.random.default_rng(seed)
    N, D = 30, 3
    X = rng.standard_normal((N, D))
    y = np.sin(X).sum(1) + 0.1 * rng.standard_normal(N)
    lsx = np.log(X.std(0))
    hyp = np.r_[lsx + rng.uniform(-1, 1, D), rng.uniform(-0.5, 0.5), math.log(0.1)]
    v, g = neg_log_marglik(hyp, X, y)
    # inside the curbs the penalty is negligible: value matches the dense formula
    assert abs(v - nlml_dense(hyp, X, y)) < 1e-8 * max(1.0, abs(v))
    gf = central_fd(lambda h: neg_log_marglik(h, X, y)[0], hyp)
    assert rel_err(g, gf) < 1e-6


def test_full_nlml_gradient_with_active_penalties():
    rng = np.random.default_rng(3)
    N, D = 25, 2
    X = rng.standard_normal((N, D))
    y = np.cos(X[:, 0]) + 0.1 * rng.standard_normal(N)
    lsx = np.log(X.std(0))
    s = GPTrainSettings()
    # first length-scale 1.2 log(100) beyond its curb; sn/sf = 500^1.1 (the even power curbs
    # both sides; this side keeps the likelihood itself benign, sn = 0.1, so central
    # differences stay accurate)
    lsn = math.log(0.1)
    hyp = np.r_[lsx + np.array([1.2 * math.log(100), 0.0]), lsn - 1.1 * math.log(500), lsn]
    v, g = neg_log_marglik(hyp, X, y, s)
    pen = 1.2**30 + 1.1**30
    assert abs(v - nlml_dense(hyp, X, y) - pen) < 1e-6 * pen
    gf = central_fd(lambda h: neg_log_marglik(h, X, y, s)[0], hyp)
    assert rel_err(g, gf) < 1e-6


@pytest.mark.parametrize("seed", [0, 1])
def test_fitc_nlml_value_and_gradients(seed):
    rng = np.random.default_rng(seed)
    N, D, M = 40, 3, 9
    X = rng.standard_normal((N, D))
    y = np.sin(X).sum(1) + 0.1 * rng.standard_normal(N)
    Xu = X[:M] + 0.2 * rng.standard_normal((M, D))
    lsx = np.log(X.std(0))
    hyp = np.r_[lsx + rng.uniform(-0.7, 0.7, D), rng.uniform(-0.5, 0.5), math.log(0.15)]
    s = GPTrainSettings()
    v, gh, gu = fitc_neg_log_marglik(hyp, Xu, X, y, s)
    ref, _ = fitc_dense(hyp, Xu, X, y, s.fitc_jitter)
    assert abs(v - ref) < 1e-8 * max(1.0, abs(v))
    gf_h = central_fd(lambda h: fitc_neg_log_marglik(h, Xu, X, y, s)[0], hyp)
    gf_u = central_fd(lambda U: fitc_neg_log_marglik(hyp, U, X, y, s)[0], Xu)
    assert gu.shape == (M, D)
    assert rel_err(gh, gf_h) < 1e-6
    assert rel_err(gu, gf_u) < 1e-6


# ------------------------------------------------------------------------------------------
# precompute / predict


def test_precompute_full_and_predict_match_dense():
    rng = np.random.default_rng(4)
    N, D, E, k = 20, 3, 2, 7
    X = rng.standard_normal((N, D))
    Y = rng.standard_normal((N, E))
    hyp = np.vstack([rng.uniform(-0.5, 0.5, (D, E)), [[0.2, -0.3]], [[-2.0, -1.5]]])
    beta, iK = precompute_full(X, Y, hyp)
    assert beta.shape == (N, E) and iK.shape == (E, N, N)
    Xs = rng.standard_normal((k, D))
    mean, var = predict(X, beta, iK, hyp, Xs)
    assert mean.shape == (k, E) and var.shape == (k, E)
    for a in range(E):
        Ky = k_naive(X, X, hyp[:, a]) + np.exp(2 * hyp[D + 1, a]) * np.eye(N)
        Kyi = np.linalg.inv(Ky)
        assert np.allclose(iK[a], iK[a].T, rtol=0, atol=0)
        assert rel_err(iK[a], Kyi) < 1e-9
        assert rel_err(beta[:, a], np.linalg.solve(Ky, Y[:, a])) < 1e-9
        for i in range(k):
            ks = k_naive(Xs[i:i + 1], X, hyp[:, a])[0]
            m_ref = ks @ np.linalg.solve(Ky, Y[:, a])
            v_ref = np.exp(2 * hyp[D, a]) - ks @ np.linalg.solve(Ky, ks)
            assert abs(mean[i, a] - m_ref) < 1e-9 * max(1.0, abs(m_ref))
            assert abs(var[i, a] - v_ref) < 1e-9


def test_precompute_fitc_matches_dense_fitc_prediction():
    rng = np.random.default_rng(5)
    N, D, E, M = 40, 2, 2, 8
    X = rng.uniform(-2, 2, (N, D))
    Y = np.column_stack([np.sin(X[:, 0]), np.cos(X[:, 1])]) + 0.1 * rng.standard_normal((N, E))
    Xu = rng.uniform(-2, 2, (M, D))
    hyp = np.vstack([np.full((D, E), math.log(0.9)), [[0.1, -0.2]], [[math.log(0.1)] * 2]])
    s = GPTrainSettings()
    beta, iK = precompute_fitc(X, Y, Xu, hyp, s)
    assert beta.shape == (M, E) and iK.shape == (E, M, M)
    Xs = rng.uniform(-2.5, 2.5, (15, D))
    mean, var = predict(Xu, beta, iK, hyp, Xs)
    for a in range(E):
        _, pred = fitc_dense(hyp[:, a], Xu, X, Y[:, a], s.fitc_jitter)
        m_ref, v_ref = pred(Xs)
        assert rel_err(mean[:, a], m_ref) < 1e-8
        assert np.max(np.abs(var[:, a] - v_ref)) < 1e-8
        assert np.all(var[:, a] > 0)


def test_fitc_with_inducing_at_training_inputs_reproduces_full_gp():
    rng = np.random.default_rng(6)
    N, D = 50, 2
    X, Y, _ = sin_data(rng, N, D, noise=0.1)
    hyp = train_full(X, Y)
    Xs = rng.uniform(-3, 3, (30, D))
    m_full, v_full = predict(X, *precompute_full(X, Y, hyp), hyp, Xs)
    m_fitc, v_fitc = predict(X, *precompute_fitc(X, Y, X, hyp), hyp, Xs)
    # FITC with Xu = X equals the full GP up to the Kuu jitter (1e-6 sf^2 vs sn^2 ~ 1e-2)
    assert np.max(np.abs(m_fitc - m_full)) < 1e-3
    assert np.max(np.abs(v_fitc - v_full)) < 1e-3
    v_f = neg_log_marglik(hyp[:, 0], X, Y[:, 0])[0]
    v_s = fitc_neg_log_marglik(hyp[:, 0], X, X, Y[:, 0])[0]
    assert abs(v_f - v_s) < 1e-2


# ------------------------------------------------------------------------------------------
# training


def test_train_full_recovers_sin_1d():
    rng = np.random.default_rng(7)
    X, Y, _ = sin_data(rng, 80, 1, noise=0.1)
    hyp = train_full(X, Y)
    assert hyp.shape == (3, 1) and np.all(np.isfinite(hyp))
    Xs = np.linspace(-2.7, 2.7, 200)[:, None]
    mean, var = predict(X, *precompute_full(X, Y, hyp), hyp, Xs)
    rmse = np.sqrt(np.mean((mean[:, 0] - np.sin(Xs[:, 0])) ** 2))
    assert rmse < 0.05
    assert 0.07 < np.exp(hyp[2, 0]) < 0.14
    assert np.all(var >= 0) and np.all(np.sqrt(var) < 0.1)


def test_train_full_recovers_3d_two_outputs_with_ard():
    rng = np.random.default_rng(8)
    D, E, noise = 3, 2, 0.05
    X, Y, _ = sin_data(rng, 200, D, noise=noise, E=E)
    hyp = train_full(X, Y, rng=0)
    Xs = rng.uniform(-2.5, 2.5, (300, D))
    mean, _ = predict(X, *precompute_full(X, Y, hyp), hyp, Xs)
    rmse = np.sqrt(np.mean((mean - f_true(Xs, E)) ** 2, axis=0))
    assert np.all(rmse < 0.05), rmse
    sn = np.exp(hyp[D + 1])
    assert np.all((sn > 0.7 * noise) & (sn < 1.3 * noise)), sn
    # ARD: output 0 ignores x2, output 1 ignores x0 and x1
    ell = np.exp(hyp[:D])
    assert ell[2, 0] > 3 * max(ell[0, 0], ell[1, 0])
    assert min(ell[0, 1], ell[1, 1]) > 3 * ell[2, 1]


def test_warm_start_from_converged_changes_little():
    rng = np.random.default_rng(9)
    X, Y, _ = sin_data(rng, 100, 2, noise=0.1, E=2)
    hyp1 = train_full(X, Y)
    hyp2 = train_full(X, Y, hyp0=hyp1)
    assert np.max(np.abs(hyp2 - hyp1)) < 1e-2
    assert penalised_value(hyp2, X, Y) <= penalised_value(hyp1, X, Y) + 1e-9


def test_restarts_never_worse():
    rng = np.random.default_rng(10)
    X, Y, _ = sin_data(rng, 60, 2, noise=0.1)
    h0 = train_full(X, Y, settings=GPTrainSettings(max_iter=5))
    h1 = train_full(X, Y, settings=GPTrainSettings(max_iter=5, restarts=2), rng=1)
    assert penalised_value(h1, X, Y) <= penalised_value(h0, X, Y)


def test_best_point_kept_when_optimiser_ends_worse(monkeypatch):
    rng = np.random.default_rng(11)
    X, Y, _ = sin_data(rng, 40, 2, noise=0.1)
    D = X.shape[1]
    start = np.r_[np.log(X.std(0)), math.log(Y.std()), math.log(Y.std() / 10)]
    better = start + np.array([0.0, 0.0, 0.0, math.log(0.12 * 10)])  # noise near the truth
    worse = start + np.array([2.0, -2.0, 1.5, 0.8])
    v_start = neg_log_marglik(start, X, Y[:, 0])[0]
    v_better = neg_log_marglik(better, X, Y[:, 0])[0]
    v_worse = neg_log_marglik(worse, X, Y[:, 0])[0]
    assert v_better < v_start < v_worse

    def fake_minimize(fun, x0, jac=None, method=None, bounds=None, options=None):
        fun(x0)
        fun(better)
        fun(worse)
        return OptimizeResult(x=worse, fun=fun(worse)[0], success=False)

    monkeypatch.setattr(curbs, "minimize", fake_minimize)
    hyp = train_full(X, Y)
    assert np.array_equal(hyp[:, 0], better)

    def fake_minimize_only_worse(fun, x0, jac=None, method=None, bounds=None, options=None):
        return OptimizeResult(x=worse, fun=math.nan, success=False)

    monkeypatch.setattr(curbs, "minimize", fake_minimize_only_worse)
    hyp = train_full(X, Y)
    assert np.array_equal(hyp[:, 0], start)
    assert hyp.shape == (D + 2, 1)


def test_iteration_cap_never_worse_than_start():
    rng = np.random.default_rng(12)
    X, Y, _ = sin_data(rng, 50, 2, noise=0.1)
    h0 = np.vstack([np.full((2, 1), 2.0), [[1.5]], [[-0.5]]])  # poor start
    hyp = train_full(X, Y, hyp0=h0, settings=GPTrainSettings(max_iter=1))
    assert penalised_value(hyp, X, Y) <= penalised_value(h0, X, Y)
    assert np.all(np.isfinite(hyp))


def test_noise_floor_is_respected():
    rng = np.random.default_rng(13)
    X = rng.uniform(-3, 3, (40, 1))
    Y = np.sin(X)  # noise-free
    s = GPTrainSettings(noise_floor=1e-2)
    hyp = train_full(X, Y, settings=s)
    assert np.exp(hyp[2, 0]) >= 1e-2 * (1 - 1e-12)
    h0 = np.array([[0.0], [0.0], [math.log(1e-5)]])  # warm start below the floor is clipped
    hyp = train_full(X, Y, hyp0=h0, settings=GPTrainSettings(noise_floor=1e-2, max_iter=1))
    assert np.exp(hyp[2, 0]) >= 1e-2 * (1 - 1e-12)


def test_cholesky_failure_names_output():
    X = np.repeat(np.linspace(-1, 1, 10)[:, None], 2, axis=0)  # duplicated rows
    Y = np.column_stack([np.sin(X[:, 0]), np.cos(X[:, 0])])
    s = GPTrainSettings(noise_floor=1e-14, snr_max=1e20)
    hyp0 = np.array([[0.0, 0.0], [0.0, math.log(1e3)], [math.log(0.1), math.log(1e-14)]])
    with pytest.raises(ValueError, match=r"output 1.*hyp\[:, 1\]"):
        train_full(X, Y, hyp0=hyp0, settings=s)
    with pytest.raises(ValueError, match=r"output 1"):
        precompute_full(X, Y, hyp0)


def test_cholesky_failures_at_trial_points_are_survived(monkeypatch):
    # duplicated inputs, noise-free targets, tiny floor: the optimiser drives sn down until
    # K_y is numerically singular at some trial points; the result must stay valid
    X = np.repeat(np.linspace(-2, 2, 15)[:, None], 3, axis=0)
    Y = np.sin(X)
    s = GPTrainSettings(noise_floor=1e-12, snr_max=1e20)
    core = gt._nlml_full_core
    fails = []

    def counting_core(*args):
        try:
            return core(*args)
        except gt.CholeskyError:
            fails.append(args[0].copy())
            raise

    monkeypatch.setattr(gt, "_nlml_full_core", counting_core)
    hyp = train_full(X, Y, settings=s)
    assert len(fails) > 0  # the failure path was exercised
    assert np.all(np.isfinite(hyp))
    beta, iK = precompute_full(X, Y, hyp)  # the returned point factorises
    assert np.all(np.isfinite(beta)) and np.all(np.isfinite(iK))
    h0 = np.array([[0.0], [0.0], [math.log(0.1)]])
    assert penalised_value(hyp, X, Y, s) < penalised_value(h0, X, Y, s)


def test_train_fitc_recovers_sin_and_improves_objective():
    rng = np.random.default_rng(14)
    X, Y, _ = sin_data(rng, 300, 1, noise=0.1)
    M = 15
    hyp, Xu = train_fitc(X, Y, M, rng=np.random.default_rng(0),
                         settings=GPTrainSettings(fitc_init_subset=60))
    assert hyp.shape == (3, 1) and Xu.shape == (M, 1)
    assert np.all(np.isfinite(hyp)) and np.all(np.isfinite(Xu))
    Xs = np.linspace(-2.7, 2.7, 200)[:, None]
    mean, var = predict(Xu, *precompute_fitc(X, Y, Xu, hyp), hyp, Xs)
    assert np.sqrt(np.mean((mean[:, 0] - np.sin(Xs[:, 0])) ** 2)) < 0.05
    assert 0.08 < np.exp(hyp[2, 0]) < 0.12
    # warm start from the result: objective does not increase, little change
    hyp2, Xu2 = train_fitc(X, Y, M, hyp0=hyp, Xu0=Xu)
    v1 = fitc_neg_log_marglik(hyp[:, 0], Xu, X, Y[:, 0])[0]
    v2 = fitc_neg_log_marglik(hyp2[:, 0], Xu2, X, Y[:, 0])[0]
    assert v2 <= v1


def test_train_fitc_never_worse_than_start(monkeypatch):
    rng = np.random.default_rng(15)
    X, Y, _ = sin_data(rng, 60, 2, noise=0.1, E=2)
    hyp0 = train_full(X, Y)
    Xu0 = X[:10].copy()

    def fake_minimize(fun, x0, jac=None, method=None, bounds=None, options=None):
        fun(x0)
        return OptimizeResult(x=x0 + 1.0, fun=math.nan, success=False)

    monkeypatch.setattr(curbs, "minimize", fake_minimize)
    hyp, Xu = train_fitc(X, Y, 10, hyp0=hyp0, Xu0=Xu0)
    assert np.array_equal(hyp, hyp0) and np.array_equal(Xu, Xu0)


# ------------------------------------------------------------------------------------------
# validation


def test_settings_validation():
    for kw in [dict(noise_floor=0.0), dict(noise_floor=math.nan), dict(ls_ratio=1.0),
               dict(snr_max=0.5), dict(penalty_power=3), dict(penalty_power=0),
               dict(max_iter=0), dict(restarts=-1), dict(max_iter=2.5),
               dict(fitc_jitter=-1e-6), dict(restart_scale=0.0), dict(fitc_init_subset=0)]:
        name = next(iter(kw))
        with pytest.raises(ValueError, match=name):
            GPTrainSettings(**kw)


def test_bad_inputs_raise():
    rng = np.random.default_rng(16)
    X = rng.standard_normal((10, 2))
    Y = rng.standard_normal((10, 1))
    hyp = np.zeros((4, 1))
    with pytest.raises(ValueError, match="X"):
        train_full(X[:, 0], Y)
    with pytest.raises(ValueError, match="rows"):
        train_full(X, Y[:9])
    with pytest.raises(ValueError, match="at least 1 row"):
        train_full(np.zeros((0, 2)), np.zeros((0, 1)))
    Xn = X.copy()
    Xn[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"X contains a non-finite.*\(3, 1\)"):
        train_full(Xn, Y)
    Yn = Y.copy()
    Yn[2, 0] = np.inf
    with pytest.raises(ValueError, match="Y contains a non-finite"):
        train_full(X, Yn)
    with pytest.raises(ValueError, match="hyp0"):
        train_full(X, Y, hyp0=np.zeros((3, 1)))
    with pytest.raises(ValueError, match="hyp_a"):
        neg_log_marglik(np.zeros(3), X, Y[:, 0])
    with pytest.raises(ValueError, match="y must"):
        neg_log_marglik(hyp[:, 0], X, Y)
    with pytest.raises(ValueError, match="n_inducing"):
        train_fitc(X, Y, 0)
    with pytest.raises(ValueError, match="n_inducing"):
        train_fitc(X, Y, 11)
    with pytest.raises(ValueError, match="Xu0"):
        train_fitc(X, Y, 3, Xu0=np.zeros((4, 2)))
    with pytest.raises(ValueError, match="Xu0"):
        train_fitc(X, Y, 3, Xu0=np.zeros((3, 1)))
    with pytest.raises(ValueError, match="Xu"):
        precompute_fitc(X, Y, np.zeros((3, 3)), hyp)
    with pytest.raises(ValueError, match="Xu"):
        fitc_neg_log_marglik(hyp[:, 0], np.zeros((0, 2)), X, Y[:, 0])
    with pytest.raises(ValueError, match="hyp"):
        precompute_full(X, Y, np.zeros((4, 2)))
    beta, iK = precompute_full(X, Y, hyp)
    with pytest.raises(ValueError, match="Xstar"):
        predict(X, beta, iK, hyp, np.zeros((5, 3)))
    with pytest.raises(ValueError, match="iK"):
        predict(X, beta, iK[:, :5, :5], hyp, np.zeros((5, 2)))
    with pytest.raises(ValueError, match="beta"):
        predict(X, beta[:5], iK, hyp, np.zeros((5, 2)))
    with pytest.raises(ValueError, match="settings"):
        train_full(X, Y, settings={"max_iter": 3})


def test_progress_rule_ends_a_fit_early_near_the_same_optimum():
    """GPTrainSettings.stop_window: a fit that creeps stops after the window, not max_iter."""
    rng = np.random.default_rng(21)
    X = rng.uniform(-3, 3, (120, 3))
    Y = np.column_stack([np.sin(X[:, 0]) * np.cos(X[:, 1]), X[:, 2] ** 2 / 9])
    Y = Y + 0.05 * rng.standard_normal(Y.shape)
    calls = {"n": 0}
    core = gt._nlml_full_core

    def counting(*args):
        calls["n"] += 1
        return core(*args)

    full_s = GPTrainSettings(max_iter=300)
    stop_s = GPTrainSettings(max_iter=300, stop_window=3, stop_rtol=1e-3)
    gt._nlml_full_core = counting
    try:
        h_full = train_full(X, Y, settings=full_s)
        n_full, calls["n"] = calls["n"], 0
        h_stop = train_full(X, Y, settings=stop_s)
        n_stop = calls["n"]
    finally:
        gt._nlml_full_core = core
    assert n_stop < n_full
    v_full, v_stop = penalised_value(h_full, X, Y, full_s), penalised_value(h_stop, X, Y, full_s)
    # from a start 190 nats worse, the early stop lands within 0.1 nat of the full fit
    assert v_full <= v_stop <= v_full + 0.1
    with pytest.raises(ValueError, match="stop_window"):
        GPTrainSettings(stop_window=0)


@pytest.mark.parametrize("n_inducing", [None, 12])
def test_fit_gp_counts_every_objective_evaluation(monkeypatch, n_inducing):
    from aepilco_sym.gp import fit_gp
    from aepilco_sym.gp import fitc as fitc_mod

    rng = np.random.default_rng(12)
    E = 2
    X, Y, _ = sin_data(rng, 30, 2, noise=0.1, E=E)
    calls = {"_nlml_full_core": 0, "_fitc_core": 0}
    for mod, name in ((gt, "_nlml_full_core"), (fitc_mod, "_fitc_core")):
        real = getattr(mod, name)

        def counted(*a, real=real, name=name, **k):
            calls[name] += 1
            return real(*a, **k)

        monkeypatch.setattr(mod, name, counted)
    gp = fit_gp(X, Y, n_inducing=n_inducing, settings=GPTrainSettings(max_iter=8))
    # a full GP checks each output's start once outside the count (FITC only when its first
    # evaluation fails); a FITC evaluation calls the core once per output (its initial
    # hyperparameters: a full-GP fit on a subset)
    full_evals = calls["_nlml_full_core"] - E
    fitc_evals = 0 if n_inducing is None else calls["_fitc_core"] / E
    assert full_evals > 0 and (n_inducing is None or fitc_evals > 0)
    assert gp.train_evals == full_evals + fitc_evals


@pytest.mark.parametrize("n_inducing", [None, 15])
def test_training_gives_the_same_numbers_on_one_and_on_several_threads(n_inducing):
    from aepilco_sym.gp import fit_gp
    from aepilco_sym.native import set_block_threads

    rng = np.random.default_rng(13)
    X, Y, _ = sin_data(rng, 40, 2, noise=0.1, E=3)
    fits = []
    try:
        for threads in (1, 2, 3):
            set_block_threads(threads)
            fits.append(fit_gp(X, Y, n_inducing=n_inducing, seed=2,
                               settings=GPTrainSettings(max_iter=20, restarts=1)))
    finally:
        set_block_threads(None)
    for gp in fits[1:]:
        assert np.array_equal(gp.hyp, fits[0].hyp) and np.array_equal(gp.X, fits[0].X)
        assert np.array_equal(gp.beta, fits[0].beta)
        assert gp.train_evals == fits[0].train_evals


def test_train_fitc_names_the_output_that_fails_at_the_start():
    rng = np.random.default_rng(3)
    X = rng.standard_normal((40, 2))
    Y = np.column_stack([np.sin(X[:, 0]), np.cos(X[:, 1])])
    Xu = np.repeat(X[:1], 10, axis=0)  # ten copies of one point: Kuu singular
    hyp = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [-2.0, -2.0]])
    s = GPTrainSettings(max_iter=5, fitc_jitter=0.0)
    with pytest.raises(ValueError, match="output 0: FITC Cholesky failed at the start"):
        train_fitc(X, Y, 10, hyp0=hyp, Xu0=Xu, settings=s)
