"""The start distribution as a 2 D0 + 1 mixture: exact moments, J the components' mean,
exact gradients, the mixture's predicted moments, the learner's rule and its records."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import aepilco_sym as ae
from aepilco_sym.learning import LearnerConfig, learn
from aepilco_sym.objective.start_mixture import mixture_moments, start_components
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.runs import replay_trial, run_to_folder

from conftest import central_fd, random_cov, rel_err
from reference.synthetic import cartpole_gp_data


@pytest.mark.parametrize("lam", [0.1, 0.5, 0.9])
def test_the_components_have_the_start_distributions_mean_and_covariance(lam):
    rng = np.random.default_rng(1)
    m0, S0 = rng.standard_normal(5), random_cov(rng, 5)
    means, covs = start_components(m0, S0, lam)
    assert means.shape == (11, 5) and covs.shape == (11, 5, 5)
    m, S = mixture_moments(means, covs)
    np.testing.assert_allclose(m, m0, rtol=0, atol=1e-13)
    np.testing.assert_allclose(S, S0, rtol=1e-12, atol=1e-14)
    # the means sit at +-sqrt(lam K / 2) standard deviations along S0's Cholesky columns
    L = np.linalg.cholesky(S0)
    np.testing.assert_allclose(means[1] - m0, np.sqrt(lam * 11 / 2) * L[:, 0], atol=1e-14)
    # and a sample of the mixture is N(m0, S0) to Monte Carlo accuracy
    k = rng.integers(0, 11, 200_000)
    z = means[k] + np.einsum("ij,nj->ni", np.linalg.cholesky(covs[0]),
                             rng.standard_normal((200_000, 5)))
    np.testing.assert_allclose(z.mean(0), m0, atol=0.01)
    np.testing.assert_allclose(np.cov(z.T), S0, atol=0.01)


@pytest.mark.parametrize("bad", [1.0, -0.1, float("nan"), True, "0.5"])
def test_a_bad_share_is_named(bad):
    with pytest.raises(ValueError, match="start_mixture"):
        start_components(np.zeros(2), np.eye(2), bad)
    with pytest.raises(ValueError, match="start_mixture"):
        LearnerConfig(start_mixture=bad)


def test_a_covariance_that_is_not_positive_definite_is_refused():
    with pytest.raises(ValueError, match="positive definite"):
        start_components(np.zeros(2), np.array([[1.0, 2.0], [2.0, 1.0]]), 0.5)


@pytest.fixture(scope="module")
def objectives():
    X, Y, hyp = cartpole_gp_data(np.random.default_rng(7), 30)
    one = ae.make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=6, H=8, alpha=0.05)
    return one, replace(one, start_mixture=0.5)


def test_j_is_the_mean_of_the_components_js_and_its_gradient_is_exact(objectives):
    one, mix = objectives
    th = one.initial_params() + 0.1 * np.random.default_rng(2).standard_normal(one.n_params)
    means, covs = start_components(one.m0, one.S0, 0.5)
    parts = [replace(one, m0=m, S0=S).value_and_grad(th) for m, S in zip(means, covs, strict=True)]
    J, g = mix.value_and_grad(th)
    assert J == pytest.approx(np.mean([p[0] for p in parts]), rel=1e-13)
    np.testing.assert_allclose(g, np.mean([p[1] for p in parts], axis=0), rtol=1e-12,
                               atol=1e-14)
    assert abs(J - one.value(th)) > 1e-3  # the mixture is another objective
    fd = central_fd(lambda t: mix.value_and_grad(t)[0], th)
    assert rel_err(g, fd) < 1e-5
    assert mix.value(th) == pytest.approx(J, rel=1e-13)


def test_the_breakdown_gives_the_mixtures_predicted_moments(objectives):
    one, mix = objectives
    th = one.initial_params()
    b = mix.breakdown(th)
    means, covs = start_components(one.m0, one.S0, 0.5)
    comps = [replace(one, m0=m, S0=S).breakdown(th) for m, S in zip(means, covs, strict=True)]
    assert b["J"] == pytest.approx(mix.value(th), rel=1e-13)
    assert b["cost"] + b["explore"] == pytest.approx(b["J"], rel=1e-13)
    np.testing.assert_allclose(b["Ec"], np.mean([c["Ec"] for c in comps], 0), rtol=1e-13)
    # Var[c_t] of the mixture: mean variance plus the variance of the components' means
    ec = np.array([c["Ec"] for c in comps])
    np.testing.assert_allclose(b["Vc"], np.mean([c["Vc"] for c in comps], 0) + ec.var(0),
                               rtol=1e-12)
    M = np.array([c["M"] for c in comps])
    S = np.array([c["Sigma"] for c in comps])
    np.testing.assert_allclose(b["M"], M.mean(0), rtol=1e-13, atol=1e-15)
    d = M - M.mean(0)
    np.testing.assert_allclose(b["Sigma"], S.mean(0) + np.einsum("kti,ktj->tij", d, d) / len(comps),
                               rtol=1e-11, atol=1e-15)
    # without the mixture the breakdown is the one Gaussian's, unchanged
    direct = one.functions.breakdown(one._theta(th), *one.data_args())
    assert b is not None and one.breakdown(th)["J"] == float(direct[0])
    np.testing.assert_array_equal(one.breakdown(th)["Ec"], np.array(direct[1]).ravel())


def test_the_learner_applies_it_from_the_first_success_or_always():
    rec = [type("R", (), {"trial": t, "success": s})() for t, s in
           ((0, False), (1, False), (2, True), (3, False))]
    assert LearnerConfig(start_mixture=0.0).start_mixture_at(rec) == 0.0
    solved = LearnerConfig(start_mixture=0.5, start_mixture_when="solved")
    assert solved.start_mixture_at(rec[:2]) == 0.0
    assert solved.start_mixture_at(rec[:3]) == solved.start_mixture_at(rec) == 0.5
    always = LearnerConfig(start_mixture=0.5, start_mixture_when="always")
    assert always.start_mixture_at(rec[:1]) == 0.5
    last = LearnerConfig(trials=4, start_mixture=0.5, start_mixture_when="last")
    assert last.start_mixture_at(rec[:3]) == 0.0 and last.start_mixture_at(rec) == 0.5
    early = replace(last, trials=9, stop_after_success=2)  # ends at trial 2 + 2
    assert early.start_mixture_at(rec[:3]) == 0.0 and early.start_mixture_at(rec) == 0.5
    assert replace(last, trials=9).start_mixture_at(rec) == 0.0
    unsolved = [type("R", (), {"trial": t, "success": False})() for t in range(4)]
    assert last.start_mixture_at(unsolved) == 0.0  # a run that never succeeded: no mixture
    with pytest.raises(ValueError, match="start_mixture_when"):
        LearnerConfig(start_mixture=0.5, start_mixture_when="later")


def test_by_default_a_solved_runs_last_search_uses_it_unless_the_run_is_constrained():
    rec = [type("R", (), {"trial": t, "success": s})() for t, s in
           ((0, False), (1, False), (2, True), (3, False))]
    cfg = LearnerConfig(trials=4)
    assert cfg.start_mixture is None and cfg.start_mixture_when == "last"
    assert cfg.start_mixture_at(rec[:3]) == 0.0 and cfg.start_mixture_at(rec) == 0.5
    assert cfg.start_mixture_at(rec, constrained=True) == 0.0
    # chance constraints with the default are fine (the mixture is off), with a share not
    assert LearnerConfig(constraints=[("x", -1.0, 1.0)]).mixture_share(True) == 0.0
    # a run folder's config written before the default reads as off
    old = {k: v for k, v in LearnerConfig().to_dict().items() if not k.startswith("start_")}
    back = LearnerConfig.from_dict(old)
    assert back.start_mixture == 0.0 and back.start_mixture_when == "solved"
    assert LearnerConfig.from_dict(cfg.to_dict()) == cfg


def test_a_solved_runs_last_trial_uses_it_unless_the_problem_has_constraints():
    # every controlled trial succeeds (cost < 2 always), so trial 2 is a solved run's last
    cfg = LearnerConfig(trials=2, max_iter=2, n_centres=3, seed=1, success_threshold=2.0)
    recs = list(learn(CARTPOLE, cfg))
    assert recs[1].success and [r.start_mixture for r in recs[1:]] == [0.0, 0.5]
    boxed = replace(CARTPOLE, constraints=(("x", -5.0, 5.0),))
    recs = list(learn(boxed, cfg))
    assert recs[1].success and [r.start_mixture for r in recs[1:]] == [0.0, 0.0]
    # asked for, a constrained run uses it too: every component keeps the bounds
    recs = list(learn(boxed, replace(cfg, start_mixture=0.5)))
    assert [r.start_mixture for r in recs[1:]] == [0.0, 0.5]
    assert recs[2].pred_margin.shape == (1, CARTPOLE.horizon)


def test_a_run_records_the_mixture_and_its_trials_replay_exactly(tmp_path):
    # every controlled trial succeeds (cost < 2 always), so trial 2 is a solved run's last
    cfg = LearnerConfig(trials=2, max_iter=4, n_centres=5, seed=5, start_mixture=0.5,
                        start_mixture_when="last", success_threshold=2.0)
    recs = run_to_folder(CARTPOLE, cfg, tmp_path / "run", plots=False)
    assert [r.start_mixture for r in recs[1:]] == [0.0, 0.5]
    rp = replay_trial(tmp_path / "run", 2)
    assert rp.objective.start_mixture == 0.5 and len(rp.objective.start_data()) == 9
    res = rp.search()
    assert (res.n_eval, res.J) == (recs[2].opt_evals, recs[2].J)
    plain = list(learn(CARTPOLE, replace(cfg, start_mixture=0.0)))
    assert plain[1].J == recs[1].J  # the same run up to its last trial
    np.testing.assert_array_equal(plain[1].theta, recs[1].theta)
    assert plain[2].start_mixture == 0.0 and plain[2].J != recs[2].J
