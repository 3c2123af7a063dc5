"""Tests of the plain-numpy reference (reference/numpy_ref.py).

Three kinds of checks:

* oracle: every block against numbers from the original PILCO package (gp0, gp2, gTrig,
  gSat, lossSat), copied verbatim into tests/data/pilco_oracle.json (encoding in its
  "meta" field: arrays are {"shape", "data"} nested row-major; Octave's 1-based indices);
* Monte Carlo: 2e5 samples, every moment within 5 standard errors (estimated from the
  samples); the composed cart-pole step samples the GP latent f as well, so its mean AND
  covariance are checked; negative controls show the checker rejects wrong moments;
* limits and bookkeeping: S = 0 gives the plain prediction and its Jacobian, theta packing,
  the rollout objective's assembly.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from aepilco_sym.problems import get_problem

from conftest import ORACLE_PATH
from reference import numpy_ref as nr

ORACLE = json.loads(ORACLE_PATH.read_text())
N_MC = 200_000
NSIG = 5.0


def arr(v) -> np.ndarray:
    """Decode one oracle value ({"shape", "data"} or a scalar) to a float array."""
    if isinstance(v, dict):
        return np.asarray(v["data"], float).reshape(v["shape"])
    return np.asarray(v, float)


def close(a, b, rtol=1e-9, atol=1e-12):
    np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=rtol, atol=atol)


def random_spd(rng, D, scale=1.0):
    A = rng.standard_normal((D, D))
    return scale * (A @ A.T / D + 0.1 * np.eye(D))


# ---- oracle ----------------------------------------------------------------------------
@pytest.mark.parametrize("block,latent", [("gp0", True), ("gp2", False)])
def test_gp_moments_oracle(block, latent):
    for case in ORACLE[block]["cases"]:
        X, Y, hyp = arr(case["inputs"]), arr(case["targets"]), arr(case["hyp"])
        E = hyp.shape[1]
        beta, iK = nr.gp_weights(X, Y, hyp)
        M, S, C = nr.gp_moments(arr(case["m"]).ravel(), arr(case["s"]), X, beta, iK, hyp, latent)
        close(M, arr(case["M"]).reshape(E))
        close(S, arr(case["S"]).reshape(E, E), atol=1e-11)  # beta's conditioning (sn ~ 0.04)
        close(C, arr(case["V"]).reshape(-1, E))


def test_gp_moments_ignores_iK_without_latent_var():
    case = ORACLE["gp2"]["cases"][1]
    X, Y, hyp = arr(case["inputs"]), arr(case["targets"]), arr(case["hyp"])
    beta, iK = nr.gp_weights(X, Y, hyp)
    m, s = arr(case["m"]).ravel(), arr(case["s"])
    a = nr.gp_moments(m, s, X, beta, iK, hyp, latent_var=False)
    b = nr.gp_moments(m, s, X, beta, None, hyp, latent_var=False)
    for x, y in zip(a, b, strict=True):
        close(x, y, rtol=0, atol=0)


def test_trig_oracle():
    for case in ORACLE["gTrig"]["cases"]:
        idx = arr(case["i"]).astype(int).ravel() - 1  # oracle indices are 1-based
        M, S, C = nr.trig(arr(case["m"]).ravel(), arr(case["v"]), idx, arr(case["e"]).ravel())
        close(M, arr(case["M"]).ravel())
        close(S, arr(case["V"]))
        close(C, arr(case["C"]))  # (D, 2I), non-zero rows only at idx


def test_squash_oracle():
    for case in ORACLE["gSat"]["cases"]:
        m = np.atleast_1d(arr(case["m"]).ravel())
        v = np.atleast_2d(arr(case["v"]))
        idx = np.atleast_1d(arr(case["i"]).astype(int).ravel()) - 1
        C_or = arr(case["C"]).reshape(m.size, idx.size)
        # squash() squashes all its entries: the oracle's partial case (only x_3 squashed)
        # is the marginal of x[idx]; rows of C outside idx vanish (C = E[du/dx]).
        M, S, C = nr.squash(m[idx], v[np.ix_(idx, idx)], arr(case["e"]).ravel())
        close(M, arr(case["M"]).ravel())
        close(S, np.atleast_2d(arr(case["S"])))
        close(C, C_or[idx])
        assert np.all(np.delete(C_or, idx, axis=0) == 0)


def test_sat_cost_oracle():
    for case in ORACLE["lossSat"]["cases"]:
        Q, w = arr(case["Q"]), float(case["width"])
        close(Q / w**2, arr(case["W"]))  # the oracle's W convention
        L, V, C = nr.sat_cost(
            arr(case["m"]).ravel(), arr(case["s"]), Q, arr(case["z"]).ravel(), [w]
        )
        close(L, case["L"])
        close(V, case["S"])
        close(C, arr(case["C"]).ravel())


# ---- Monte Carlo -----------------------------------------------------------------------
def mc_score(x, y, M, Sy, Cxy=None) -> float:
    """Largest |analytic - sample| / (NSIG standard errors) over the mean, covariance and
    (optionally) input-output covariance Cov[x, y] = S C. <= 1 means consistent."""
    n = len(y)
    xc, yc = x - x.mean(0), y - y.mean(0)
    worst = np.max(np.abs(y.mean(0) - M) / (NSIG * y.std(0) / np.sqrt(n)))

    def cov_score(a, b, target):
        score = 0.0
        for i in range(a.shape[1]):
            prod = a[:, i : i + 1] * b  # (n, k)
            se = prod.std(0) / np.sqrt(n)
            score = max(score, np.max(np.abs(prod.mean(0) - target[i]) / (NSIG * se + 1e-15)))
        return score

    worst = max(worst, cov_score(yc, yc, Sy))
    if Cxy is not None:
        worst = max(worst, cov_score(xc, yc, Cxy))
    return float(worst)


def test_trig_mc():
    rng = np.random.default_rng(1)
    m, S = rng.standard_normal(4), random_spd(rng, 4, 0.6)
    idx = [1, 3]
    x = rng.multivariate_normal(m, S, N_MC)
    y = np.stack([f(x[:, i]) for i in idx for f in (np.sin, np.cos)], 1)
    M, Sy, C = nr.trig(m, S, idx)
    assert mc_score(x, y, M, Sy, S @ C) <= 1


def test_squash_mc():
    rng = np.random.default_rng(2)
    m, S, u_max = np.array([0.4, -1.1]), random_spd(rng, 2, 0.8), np.array([3.0, 0.5])
    v = rng.multivariate_normal(m, S, N_MC)
    u = u_max * (9 * np.sin(v) + np.sin(3 * v)) / 8
    M, Su, C = nr.squash(m, S, u_max)
    assert mc_score(v, u, M, Su, S @ C) <= 1
    # negative control: dropping the third harmonic is detected
    M2, Su2, C2 = nr.squash(m, S, u_max)
    assert mc_score(v, u_max * np.sin(v), M2, Su2, S @ C2) > 1


@pytest.mark.parametrize("latent", [True, False])
def test_gp_moments_mc(latent):
    case = ORACLE["gp0"]["cases"][0]
    X, Y, hyp = arr(case["inputs"]), arr(case["targets"]), arr(case["hyp"])
    beta, iK = nr.gp_weights(X, Y, hyp)
    m, S = arr(case["m"]).ravel(), arr(case["s"])
    rng = np.random.default_rng(3)
    x = rng.multivariate_normal(m, S, N_MC)
    mu, var = nr.gp_mean_var(x, X, beta, iK, hyp)
    # the latent f given x is N(mu(x), diag(var(x))) (independent outputs)
    y = mu + np.sqrt(np.maximum(var, 0)) * rng.standard_normal(mu.shape) if latent else mu
    M, Sy, C = nr.gp_moments(m, S, X, beta, iK, hyp, latent_var=latent)
    if not latent:
        Sy = Sy - nr.GP2_JITTER * np.eye(len(M))
    assert mc_score(x, y, M, Sy, S @ C) <= 1


def gaussian_like(rng, z, n):
    """n samples of the Gaussian with the sample mean and covariance of z (n_z, k): the
    moment-matching surrogate PILCO substitutes for a non-Gaussian intermediate."""
    return rng.multivariate_normal(z.mean(0), np.cov(z.T), n)


def test_rbf_policy_mc():
    """v(x) is exact; squash acts on the Gaussian surrogate of (x, v) (PILCO's approximation),
    so the staged MC samples (x, v) from N([m; M_v], [[S, S C_v], [., S_v]])."""
    rng = np.random.default_rng(4)
    P, U, nc = 3, 2, 8
    m, S = rng.standard_normal(P) * 0.5, random_spd(rng, P, 0.5)
    centres = rng.multivariate_normal(m, S, nc)
    targets, log_ls = rng.standard_normal((nc, U)), np.log(rng.uniform(0.7, 1.5, (P, U)))
    u_max = np.array([2.0, 5.0])
    hyp = np.vstack([log_ls, np.zeros((1, U)), np.full((1, U), np.log(0.01))])
    beta, _ = nr.gp_weights(centres, targets, hyp)
    Mv, Sv, Cv = nr.gp_moments(m, S, centres, beta, None, hyp, latent_var=False)
    xv = rng.multivariate_normal(
        np.concatenate([m, Mv]), np.block([[S, S @ Cv], [(S @ Cv).T, Sv]]), N_MC
    )
    x, v = xv[:, :P], xv[:, P:]
    u = u_max * (9 * np.sin(v) + np.sin(3 * v)) / 8
    M, Su, C = nr.rbf_policy(m, S, centres, targets, log_ls, u_max)
    assert mc_score(x, u, M, Su, S @ C) <= 1
    # the exact (non-Gaussianised) policy output is close but not identical
    xe = rng.multivariate_normal(m, S, N_MC)
    ue = nr.rbf_policy_mean(xe, centres, targets, log_ls, u_max)
    assert np.all(np.abs(ue.mean(0) - M) < 0.1 * ue.std(0))


def test_sat_cost_mc_two_widths():
    rng = np.random.default_rng(5)
    D = 4
    m, S = rng.standard_normal(D) * 0.4, random_spd(rng, D, 0.3)
    Cq = rng.standard_normal((2, D))  # rank-deficient Q
    Q, z, widths = Cq.T @ Cq, rng.standard_normal(D) * 0.3, [0.5, 1.5]
    x = rng.multivariate_normal(m, S, N_MC)
    d2 = np.einsum("ni,ij,nj->n", x - z, Q, x - z)
    c = np.mean([1 - np.exp(-d2 / (2 * w * w)) for w in widths], 0)[:, None]
    L, V, C = nr.sat_cost(m, S, Q, z, widths)
    assert mc_score(x, c, np.array([L]), np.array([[V]]), (S @ C)[:, None]) <= 1


def cartpole_setup(seed=6, N=20, nc=10):
    """Cart pole with a small random dynamics GP and a random RBF policy."""
    prob = get_problem("cartpole")
    rng = np.random.default_rng(seed)
    m = np.array([0.1, -0.2, 0.3, 2.5])
    S = random_spd(rng, 4, 0.1)
    xs = rng.multivariate_normal(m, S, N)
    X = prob.gp_inputs(xs, rng.uniform(-8, 8, (N, 1)))
    Y = 0.3 * rng.standard_normal((N, prob.n_state))
    hyp = np.vstack(
        [
            np.log(rng.uniform(0.8, 3.0, (prob.n_gp_in, prob.n_state))),
            np.log(rng.uniform(0.3, 0.6, (1, prob.n_state))),
            np.log(np.full((1, prob.n_state), 0.05)),
        ]
    )
    hyp[prob.n_gp_in - 1] = np.log(8.0)  # the action's length-scale, u in [-10, 10]
    beta, iK = nr.gp_weights(X, Y, hyp)
    gp = dict(X=X, beta=beta, iK=iK, hyp=hyp)
    M1, S1 = nr.augment_moments(m, S, prob)
    pi = list(prob.policy_idx)
    policy = dict(
        centres=rng.multivariate_normal(M1[pi], S1[np.ix_(pi, pi)] + 1e-9 * np.eye(len(pi)), nc),
        targets=rng.standard_normal((nc, prob.n_actions)),
        log_ls=np.log(rng.uniform(0.5, 1.5, (len(pi), prob.n_actions))),
    )
    return prob, m, S, gp, policy, rng


def sample_step(prob, x, gp, policy, rng):
    """Exact samples of x_{t+1} given samples x of x_t: deterministic policy, sampled latent f."""
    y = prob.augment(x)
    u = nr.rbf_policy_mean(
        y[:, list(prob.policy_idx)],
        policy["centres"],
        policy["targets"],
        policy["log_ls"],
        np.asarray(prob.u_max),
    )
    mu, var = nr.gp_mean_var(prob.gp_inputs(x, u), gp["X"], gp["beta"], gp["iK"], gp["hyp"])
    return x + mu + np.sqrt(np.maximum(var, 0)) * rng.standard_normal(mu.shape)


def sample_step_surrogate(prob, m, S, gp, policy, rng, n_stage=4 * N_MC):
    """Samples of x_{t+1} under PILCO's moment matching: every non-Gaussian intermediate joint
    ([x; trig], then with v, then with u) is replaced by a Gaussian with its moments, here
    estimated from n_stage samples. Uses only the problem's deterministic maps, no composed
    moments from numpy_ref. Returns (x_t, x_{t+1}) samples (N_MC each)."""
    D0, D1, U = prob.n_state, prob.n_aug, prob.n_actions
    pi = list(prob.policy_idx)
    hyp = np.vstack([policy["log_ls"], np.zeros((1, U)), np.full((1, U), np.log(0.01))])
    beta_p, _ = nr.gp_weights(policy["centres"], policy["targets"], hyp)
    y = gaussian_like(rng, prob.augment(rng.multivariate_normal(m, S, n_stage)), n_stage)
    v, _ = nr.gp_mean_var(y[:, pi], policy["centres"], beta_p, None, hyp)
    yv = gaussian_like(rng, np.hstack([y, v]), n_stage)
    v = yv[:, D1:]
    yu = gaussian_like(rng, np.hstack([yv[:, :D1], u_of_v(prob, v)]), N_MC)
    mu, var = nr.gp_mean_var(
        yu[:, pi + [D1 + k for k in range(U)]], gp["X"], gp["beta"], gp["iK"], gp["hyp"]
    )
    x = yu[:, :D0]
    return x, x + mu + np.sqrt(np.maximum(var, 0)) * rng.standard_normal(mu.shape)


def u_of_v(prob, v):
    u_max = np.asarray(prob.u_max)
    return u_max * (9 * np.sin(v) + np.sin(3 * v)) / 8


def test_augment_moments_mc():
    prob, m, S, _, _, rng = cartpole_setup()
    x = rng.multivariate_normal(m, S, N_MC)
    M1, S1 = nr.augment_moments(m, S, prob)
    assert mc_score(x, prob.augment(x), M1, S1) <= 1


def test_propagate_mc():
    """propagate == moments of the staged Gaussian-surrogate process (the stage estimates
    use 4x the final sample count, so their noise inflates the score by ~10%)."""
    prob, m, S, gp, policy, rng = cartpole_setup()
    x, x1 = sample_step_surrogate(prob, m, S, gp, policy, rng)
    M, S1 = nr.propagate(m, S, prob, gp, policy)
    assert np.max(np.abs(M - m)) > 0.05  # a non-trivial step
    assert mc_score(x, x1, M, S1) <= 1
    # a callable policy gives the same moments as the dict form
    pol = lambda mp, Sp: nr.rbf_policy(
        mp, Sp, policy["centres"], policy["targets"], policy["log_ls"], prob.u_max
    )
    M_c, S_c = nr.propagate(m, S, prob, gp, pol)
    close(M_c, M, rtol=0, atol=0)
    close(S_c, S1, rtol=0, atol=0)


def test_propagate_mc_negative_controls():
    """The MC check is sharp enough to reject plausible mistakes."""
    prob, m, S, gp, policy, rng = cartpole_setup()
    x, x1 = sample_step_surrogate(prob, m, S, gp, policy, rng)
    M, S1 = nr.propagate(m, S, prob, gp, policy)
    # (i) without tr(iK Q): latent variance sf^2 everywhere
    M_i, S_i = nr.propagate(m, S, prob, dict(gp, iK=np.zeros_like(gp["iK"])), policy)
    assert mc_score(x, x1, M_i, S_i) > 1
    # (ii) without the cross-covariance Cov[x, delta] (x and delta treated as independent)
    S_ii = S + np.cov((x1 - x).T)
    assert mc_score(x, x1, M, S_ii) > 1
    # (iii) the policy sees the mean action only (its output variance dropped)
    pol = lambda mp, Sp: nr.rbf_policy(
        mp, 0 * Sp, policy["centres"], policy["targets"], policy["log_ls"], prob.u_max
    )
    M_iii, S_iii = nr.propagate(m, S, prob, gp, pol)
    assert mc_score(x, x1, M_iii, S_iii) > 1


def test_propagate_close_to_exact_mc():
    """Moment matching is an approximation: against exact sampling of one and two steps it
    is close, not exact. With this deliberately wiggly random GP (length-scales ~1, input
    std ~0.3) the observed error is 0.12-0.2 sd in the mean and 9-14% in the sd; the bound
    is a sanity check that would catch a wrong layout, not an accuracy claim."""
    prob, m, S, gp, policy, rng = cartpole_setup(seed=7)
    x1 = sample_step(prob, rng.multivariate_normal(m, S, N_MC), gp, policy, rng)
    x2 = sample_step(prob, x1, gp, policy, rng)
    M1, S1 = nr.propagate(m, S, prob, gp, policy)
    M2, S2 = nr.propagate(M1, S1, prob, gp, policy)
    for (M, Sn), xs in (((M1, S1), x1), ((M2, S2), x2)):
        sd = np.sqrt(np.diag(Sn))
        assert np.max(np.abs(M - xs.mean(0)) / sd) < 0.3
        assert np.max(np.abs(sd / xs.std(0) - 1)) < 0.25


# ---- limits: deterministic input -------------------------------------------------------
def test_gp_moments_zero_input_covariance():
    case = ORACLE["gp0"]["cases"][1]
    X, Y, hyp = arr(case["inputs"]), arr(case["targets"]), arr(case["hyp"])
    beta, iK = nr.gp_weights(X, Y, hyp)
    m = arr(case["m"]).ravel()
    M, Sy, C = nr.gp_moments(m, np.zeros((3, 3)), X, beta, iK, hyp)
    mu, var = nr.gp_mean_var(m[None], X, beta, iK, hyp)
    close(M, mu[0])
    close(Sy, np.diag(var[0]), atol=1e-12)
    h = 1e-6
    J = np.stack(
        [
            (
                nr.gp_mean_var(m[None] + h * e, X, beta, None, hyp)[0][0]
                - nr.gp_mean_var(m[None] - h * e, X, beta, None, hyp)[0][0]
            )
            / (2 * h)
            for e in np.eye(3)
        ]
    )
    close(C, J, rtol=1e-6, atol=1e-8)  # C = Jacobian^T at S = 0


def test_trig_squash_policy_zero_input_covariance():
    m = np.array([0.3, -1.2, 2.0])
    M, Sy, C = nr.trig(m, np.zeros((3, 3)), [0, 2])
    close(M, [np.sin(0.3), np.cos(0.3), np.sin(2.0), np.cos(2.0)])
    assert np.all(Sy == 0)
    M, Sy, C = nr.squash([0.7], [[0.0]], [4.0])
    close(M, 4 * (9 * np.sin(0.7) + np.sin(2.1)) / 8)
    close(C, 4 * (9 * np.cos(0.7) + 3 * np.cos(2.1)) / 8)
    rng = np.random.default_rng(8)
    c, t, ll = rng.standard_normal((5, 3)), rng.standard_normal((5, 1)), np.zeros((3, 1))
    M, Sy, C = nr.rbf_policy(m, np.zeros((3, 3)), c, t, ll, [2.0])
    # not exact: gp2's 1e-6 jitter on Var[v] is squashed as well
    close(M, nr.rbf_policy_mean(m[None], c, t, ll, [2.0])[0], rtol=1e-5)
    close(Sy, 0, atol=1e-5)


# ---- theta and the rollout objective ---------------------------------------------------
def test_pack_unpack_theta():
    rng = np.random.default_rng(9)
    c, t, ll = rng.standard_normal((4, 5)), rng.standard_normal((4, 1)), rng.standard_normal((5, 1))
    theta = nr.pack_theta(c, t, ll)
    assert theta.shape == (4 * 5 + 4 + 5,)
    close(theta[:5], c[0], rtol=0, atol=0)  # row-major
    for a, b in zip(nr.unpack_theta(theta, 4, 5, 1), (c, t, ll), strict=True):
        close(a, b, rtol=0, atol=0)
    with pytest.raises(ValueError, match="expected"):
        nr.unpack_theta(theta[:-1], 4, 5, 1)


def test_rollout_cost_assembly():
    prob, m, S, gp, policy, _ = cartpole_setup()
    nc, H = len(policy["centres"]), 4
    theta = nr.pack_theta(policy["centres"], policy["targets"], policy["log_ls"])
    out = nr.rollout_cost(theta, prob, gp, m, S, H, alpha=0.0, n_centres=nc)
    assert out["M"].shape == (H, 4) and out["Sigma"].shape == (H, 4, 4)
    mt, St = m, S
    for t in range(H):  # manual loop: states t = 1..H, the initial one not counted
        mt, St = nr.propagate(mt, St, prob, gp, policy)
        close(out["M"][t], mt)
        close(out["Sigma"][t], St)
        L, V, _ = nr.sat_cost(
            *nr.augment_moments(mt, St, prob), prob.cost_Q(), prob.cost_target, prob.cost_widths
        )
        close(out["cost_mean"][t], L)
        close(out["cost_var"][t], V)
        close(out["logdet"][t], np.linalg.slogdet(St)[1], rtol=1e-8)
    close(out["J"], np.sum(out["cost_mean"]))
    alpha = 0.3
    out_a = nr.rollout_cost(theta, prob, gp, m, S, H, alpha=alpha, n_centres=nc)
    close(out_a["J"], out["J"] - alpha * np.sum(out["logdet"]))  # alpha > 0 rewards entropy
    assert np.all((out["cost_mean"] >= 0) & (out["cost_mean"] <= 1) & (out["cost_var"] >= 0))


def test_rollout_cost_step_cost_mc():
    """The cost of step t is the saturating cost under the Gaussian N(M_t, Sigma_t),
    trig-augmented and Gaussianised (PILCO), not the cost of exact samples."""
    prob, m, S, gp, policy, rng = cartpole_setup()
    theta = nr.pack_theta(policy["centres"], policy["targets"], policy["log_ls"])
    out = nr.rollout_cost(theta, prob, gp, m, S, 2, n_centres=len(policy["centres"]))
    x = rng.multivariate_normal(out["M"][1], out["Sigma"][1], N_MC)
    y = gaussian_like(rng, prob.augment(x), N_MC)
    d = (y - np.asarray(prob.cost_target)) @ np.asarray(prob.cost_C).T
    c = (1 - np.exp(-np.sum(d * d, 1) / (2 * prob.cost_widths[0] ** 2)))[:, None]
    assert mc_score(y, c, out["cost_mean"][1:], out["cost_var"][1:, None]) <= 1
