"""The learning loop and its settings: success rule, alpha schedule, stop rule, records."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace as R

import numpy as np
import pytest

from aepilco_sym.gp import GPTrainSettings
from aepilco_sym.learning import LearnerConfig, SuccessRule, learn, trials_to_success
from aepilco_sym.plant import simulator
from aepilco_sym.problems import CARTPOLE


def test_success_rule():
    rule = SuccessRule(0.1, 10)
    c = np.ones(40)
    assert not rule(c)
    c[-10:] = 0.05
    assert rule(c)
    c[-3] = 0.2
    assert not rule(c)
    assert not rule(np.zeros(5))  # shorter than the hold


def test_alpha_schedule_and_config_checks():
    assert LearnerConfig().alpha_at(3, 0.3) == 0.0
    assert LearnerConfig(method="aepilco").alpha_at(1, CARTPOLE.default_alpha) == 0.3
    cfg = LearnerConfig(method="aepilco", alpha=0.1, alpha_decay=0.2)
    assert math.isclose(cfg.alpha_at(2, None), 0.1 * math.exp(-0.4))
    for bad in ({"alpha": float("nan")}, {"alpha_decay": -1.0}, {"trials": 0},
                {"optimizer": "sgd"}, {"method": "ppo"}, {"seed": -1}, {"seed": 1.5},
                {"policy": "mlp"}, {"backend": "gpu"}, {"method": "pilco", "alpha": 0.2},
                {"policy": "linear", "n_centres": 5}, {"optimizer": "lbfgsb", "stall_window": 10},
                {"optimizer": "bfgs-wp", "stall_window": 10, "stall_tol": -1.0},
                {"gp_stop_window": 0}, {"gp_stop_rtol": -1e-3}, {"gp_stop_rtol": math.nan}):
        with pytest.raises(ValueError):
            LearnerConfig(**bad)


def test_the_loop_trains_the_gp_with_the_configured_progress_rule(monkeypatch):
    import aepilco_sym.learning.loop as loop

    seen = []
    real = loop.fit_gp

    def spy(X, Y, **kw):
        seen.append(kw["settings"])
        return real(X, Y, **kw)

    monkeypatch.setattr(loop, "fit_gp", spy)
    cfg = LearnerConfig(trials=1, max_iter=2, n_centres=5, gp_max_iter=40,
                        gp_stop_window=4, gp_stop_rtol=2e-3)
    list(learn(CARTPOLE, cfg))
    assert seen == [GPTrainSettings(max_iter=40, stop_window=4, stop_rtol=2e-3)]
    assert cfg.gp_settings(600, 300) == GPTrainSettings(max_iter=100, stop_window=4,
                                                        stop_rtol=2e-3)
    assert LearnerConfig().gp_settings(300, 300).progress() is None  # default: no rule


def test_fitc_ramp_caps_the_first_sparse_fits_by_the_points_left_out():
    """ceil(fitc_max_iter (N - M) / M), the whole cap from N = 2M; the full GP's unchanged."""
    on = LearnerConfig()  # the default since 2026-12-20
    caps = {n: on.gp_settings(n, 300).max_iter for n in (280, 300, 301, 320, 450, 599, 600,
                                                          2400)}
    assert caps == {280: 300, 300: 300, 301: 1, 320: 7, 450: 50, 599: 100, 600: 100,
                    2400: 100}
    off = LearnerConfig(fitc_ramp=False)
    assert {off.gp_settings(n, 300).max_iter for n in (301, 320, 2400)} == {100}


def test_the_learner_trains_fitc_with_the_ramped_cap(monkeypatch):
    """Past the switch the learner asks fit_gp for the cap of its data size."""
    from aepilco_sym.learning import loop

    seen, real = [], loop.fit_gp

    def spy(X, Y, **kw):
        seen.append((len(X), kw["n_inducing"], kw["settings"].max_iter))
        return real(X, Y, **kw)

    monkeypatch.setattr(loop, "fit_gp", spy)
    p = dataclasses.replace(CARTPOLE, n_inducing=50)  # the switch inside two short trials
    list(learn(p, LearnerConfig(trials=2, max_iter=2, n_centres=5, fitc_ramp=True,
                                fitc_max_iter=20)))
    assert seen == [(40, 50, 300), (80, 50, 12)]  # full GP, then FITC at ceil(20 * 30 / 50)


def test_aepilco_without_a_weight_is_a_clear_error():
    """A system without default_alpha used to run AEPILCO at alpha = 0 silently."""
    mine = dataclasses.replace(CARTPOLE, name="no_alpha", default_alpha=None)
    with pytest.raises(ValueError, match="no default_alpha, so give alpha"):
        next(learn(mine, LearnerConfig(method="aepilco", trials=1)))
    assert LearnerConfig(method="aepilco", alpha=0.2).alpha_at(1, None) == 0.2


def test_old_setting_names_are_read():
    cfg = LearnerConfig.from_dict({"problem": "cartpole", "kernel": "graph", "compiled": True,
                                   "trials": 3, "an_unknown_key": 1, "optimizer": "bfgs"})
    assert (cfg.backend, cfg.c_objective, cfg.trials) == ("graph", True, 3)
    assert cfg.optimizer == "lbfgsb"  # 'bfgs' meant scipy's L-BFGS-B


def test_trials_to_success():
    recs = [R(trial=0, success=False), R(trial=1, success=False), R(trial=2, success=True),
            R(trial=3, success=True)]
    assert trials_to_success(recs) == (2, True)
    assert trials_to_success(recs + [R(trial=4, success=False)]) == (2, False)
    assert trials_to_success(recs[:2]) == (None, False)


def test_stop_after_success_ends_the_run():
    marks = [R(trial=0, success=False), R(trial=1, success=False), R(trial=2, success=True)]
    assert not LearnerConfig(trials=5).finished(marks)
    assert LearnerConfig(trials=5, stop_after_success=0).finished(marks)
    assert not LearnerConfig(trials=5, stop_after_success=2).finished(marks)
    later = marks + [R(trial=3, success=False), R(trial=4, success=True)]
    assert LearnerConfig(trials=9, stop_after_success=2).finished(later)
    assert LearnerConfig(trials=4).finished(later)
    assert not LearnerConfig(trials=1, stop_after_success=0).finished([])
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="stop_after_success"):
            LearnerConfig(stop_after_success=bad)
    # learn() yields nothing more once the history meets the stop rule
    history = [R(trial=k, success=s.success, rollouts=[], theta=None, hyp=None, Xu=None)
               for k, s in enumerate(marks)]
    assert list(learn(CARTPOLE, LearnerConfig(trials=5, stop_after_success=0),
                      history=history)) == []


def test_learn_records_shapes():
    cfg = LearnerConfig(trials=1, max_iter=3, n_centres=5, seed=1)
    recs = list(learn(CARTPOLE, cfg))
    assert [r.trial for r in recs] == [0, 1]
    r = recs[1]
    assert r.n_train == 40 and r.pred_cost.shape == r.real_cost.shape == (40,)
    assert r.final_state.shape == (4,) and r.theta.shape == (5 * 5 + 5 + 5,)
    assert r.hyp.shape == (8, 4) and r.Xu is None
    assert np.all(r.pred_cost_std >= 0) and r.t_opt > 0 and r.opt_evals >= 1
    assert np.allclose(r.real_cost, r.rollouts[0].cost[1:])
    assert recs[0].t_cpu > 0 and r.t_cpu > 0  # CPU seconds of the trial, all threads


def test_the_loop_runs_a_linear_policy():
    """LinearPolicy (theta = [W (U,P); b]) through the same loop: the rollout is its own."""
    recs = list(learn(CARTPOLE, LearnerConfig(trials=1, max_iter=3, policy="linear", seed=2)))
    r = recs[1]
    assert r.theta.shape == (CARTPOLE.n_policy_in + 1,)
    W, b = r.theta[:-1], r.theta[-1]
    x = r.rollouts[0].x_obs[5]
    y = CARTPOLE.augment(x)[list(CARTPOLE.policy_idx)]
    v = W @ y + b
    assert r.rollouts[0].u[5, 0] == pytest.approx(10 * (9 * np.sin(v) + np.sin(3 * v)) / 8)


def test_learn_refuses_names_for_problems():
    with pytest.raises(ValueError, match="problem must be a Problem"):
        next(learn("cartpole", LearnerConfig()))


@pytest.mark.slow
def test_learns_cartpole_swing_up_a_little():
    """End to end: after a few trials the real cost is well below the random rollout's."""
    cfg = LearnerConfig(trials=3, max_iter=60, n_centres=30, seed=0)
    recs = list(learn(CARTPOLE, cfg))
    random_cost = recs[0].real_cost.sum()
    best = min(r.real_cost.sum() for r in recs[1:])
    assert best < 0.7 * random_cost


def test_learn_takes_a_rollout_source():
    """Every rollout comes from ``collect`` with the trial's generator; the default source
    gives the same numbers as plant.simulator, which draws x0 from that generator first."""
    calls = []

    def collect(policy_fn, n_steps, rng):
        roll = simulator(CARTPOLE)(policy_fn, n_steps, rng)
        calls.append((n_steps, roll))
        return roll

    cfg = LearnerConfig(trials=1, max_iter=3, n_centres=5, gp_max_iter=20, seed=3)
    mine, default = list(learn(CARTPOLE, cfg, collect=collect)), list(learn(CARTPOLE, cfg))
    assert [n for n, _ in calls] == [40, 40]
    assert [r.rollouts[0] for r in mine] == [roll for _, roll in calls]
    for a, b in zip(mine, default, strict=True):
        assert np.array_equal(a.rollouts[0].x_obs, b.rollouts[0].x_obs)
        assert np.array_equal(a.real_cost, b.real_cost)
    assert np.array_equal(mine[1].theta, default[1].theta)


def test_a_bad_rollout_source_is_named():
    with pytest.raises(ValueError, match="collect must be callable"):
        next(learn(CARTPOLE, LearnerConfig(), collect=3))
    with pytest.raises(ValueError, match="returned list, not a Rollout"):
        next(learn(CARTPOLE, LearnerConfig(), collect=lambda f, n, rng: []))

    def short(policy_fn, n_steps, rng):
        return simulator(CARTPOLE)(policy_fn, n_steps - 1, rng)

    with pytest.raises(ValueError, match=r"'u': \(39, 1\).*expected \{.*'u': \(40, 1\)"):
        next(learn(CARTPOLE, LearnerConfig(), collect=short))


def test_a_problem_without_an_ode_needs_a_rollout_source():
    no_ode = dataclasses.replace(CARTPOLE, name="measured", ode=None)
    with pytest.raises(ValueError, match="'measured' has no ODE"):
        next(learn(no_ode, LearnerConfig()))
    rolls = []

    def collect(policy_fn, n_steps, rng):  # the plant stands in for a real one
        rolls.append(simulator(CARTPOLE)(policy_fn, n_steps, rng))
        return rolls[-1]

    rec = next(learn(no_ode, LearnerConfig(), collect=collect))
    assert rec.rollouts == rolls


class _FlatFarAway:
    """J = -exp(-|theta|^2): exactly flat (J = 0, gradient 0) far from the origin, as a
    policy whose every predicted step costs 1; a fresh draw near 0 sees the valley."""

    def __init__(self):
        self.policy = R(initial_params=lambda p, rng: 0.1 * rng.standard_normal(3))
        self.calls = 0

    def value_and_grad(self, x):
        self.calls += 1
        e = math.exp(-float(x @ x))
        return -e, 2 * e * x


def test_a_search_without_progress_starts_again_from_a_fresh_policy():
    from aepilco_sym.learning.loop import _search
    far = np.full(3, 30.0)
    obj = _FlatFarAway()
    res = _search(obj, far, LearnerConfig(max_iter=20), CARTPOLE, 4, None)
    assert res.J0 == 0.0 and res.J < -0.99  # the fresh start's search reached the valley
    assert "fresh start kept" in res.status and "no progress" in res.status
    assert res.n_eval == len(res.history) == obj.calls
    again = _search(_FlatFarAway(), far, LearnerConfig(max_iter=20), CARTPOLE, 4, None)
    assert np.array_equal(again.theta, res.theta)  # seeded by (seed, trial)
    off = _search(_FlatFarAway(), far, LearnerConfig(max_iter=20, fresh_start=False),
                  CARTPOLE, 4, None)
    assert off.J == off.J0 == 0.0 and "fresh" not in off.status


class _TwoValleys:
    """J = -exp(-|x|^2) - 0.5 exp(-|x - c|^2): a warm start near c settles in the shallow
    valley (J -0.5); a fresh draw near 0 finds the deep one (J -1)."""

    c = np.full(3, 3.0)

    def __init__(self):
        self.policy = R(initial_params=lambda p, rng: 0.1 * rng.standard_normal(3))

    def value_and_grad(self, x):
        d = x - self.c
        e0, e1 = math.exp(-float(x @ x)), 0.5 * math.exp(-float(d @ d))
        return -e0 - e1, 2 * e0 * x + 2 * e1 * d


def test_a_stuck_run_also_searches_from_a_fresh_policy():
    from aepilco_sym.learning.loop import _search
    start = _TwoValleys.c + 0.3
    cfg = LearnerConfig(max_iter=30)
    warm = _search(_TwoValleys(), start, cfg, CARTPOLE, 5, None)
    assert abs(warm.J + 0.5) < 1e-3 and "fresh" not in warm.status  # progress: no repeat
    res = _search(_TwoValleys(), start, cfg, CARTPOLE, 5, None, is_stuck=True)
    assert res.J < -0.99 and res.J0 == warm.J0
    assert "fresh start kept" in res.status and "barely lowered J" in res.status
    assert res.n_eval == len(res.history) > warm.n_eval  # both searches counted


@pytest.mark.parametrize("warm, fresh, kept, note", [
    ((5.0, False), (20.0, True), "fresh", "fresh start kept: feasible"),
    ((20.0, True), (5.0, False), "warm", "fresh start infeasible"),
    ((20.0, True), (12.0, True), "fresh", "fresh start kept"),
    ((12.0, True), (20.0, True), "warm", "fresh start not lower: 20"),
])
def test_a_stuck_ipopt_run_starts_afresh_and_keeps_a_feasible_point_first(
        monkeypatch, warm, fresh, kept, note):
    """IPOPT's J may rise to reach the bounds: only the stuck rule starts it again (never
    'no progress'), and a feasible result beats an infeasible one whatever their J."""
    from aepilco_sym.learning import loop
    from aepilco_sym.learning.optimizer import OptimResult
    made = []

    def fake(obj, theta0, **kw):
        J, ok = (warm, fresh)[len(made)]
        made.append(OptimResult(theta=np.asarray(theta0, float), J=J, J0=40.0, status="s",
                                n_eval=3, feasible=ok))
        return made[-1]

    monkeypatch.setattr(loop, "optimize_policy", fake)
    cfg = LearnerConfig(optimizer="ipopt", max_iter=5)
    obj = _TwoValleys()
    res = loop._search(obj, np.zeros(3), cfg, CARTPOLE, 5, None, is_stuck=True)
    assert len(made) == 2 and res.theta is made[kept == "fresh"].theta
    assert note in res.status and res.n_eval == 6 and res.J0 == 40.0
    made.clear()  # not stuck: one search, even where it did not lower J (IPOPT's may rise)
    warm = (40.0, True)
    one = loop._search(obj, np.zeros(3), cfg, CARTPOLE, 5, None)
    assert len(made) == 1 and one is made[0]


def _rec(trial, J0, J, success=False, alpha=0.0):
    return R(trial=trial, J0=J0, J=J, success=success, alpha=alpha)


@pytest.mark.parametrize("history, expected", [
    ([_rec(0, math.nan, math.nan)] + [_rec(k, 58.2, 58.1) for k in (1, 2, 3)], True),
    ([_rec(0, math.nan, math.nan)] + [_rec(k, 58.2, 58.1) for k in (1, 2)], False),  # too few
    ([_rec(k, 58.2, 58.1) for k in (1, 2)] + [_rec(3, 58.2, 58.1, True)], False),  # solved
    ([_rec(1, 58.2, 50.0)] + [_rec(k, 58.2, 58.1) for k in (2, 3)], False),  # 14% lower
    ([_rec(1, 58.2, 50.0)] + [_rec(k, 58.2, 58.1) for k in (2, 3, 4)], True),  # last 3 only
])
def test_a_run_is_stuck_after_failed_trials_that_barely_lowered_J(history, expected):
    from aepilco_sym.learning.loop import stuck
    assert stuck(history, LearnerConfig()) is expected
    assert stuck(history, LearnerConfig(stuck_trials=None)) is False
    assert stuck(history, LearnerConfig(stuck_trials=0)) is False


def test_a_stuck_pilco_run_explores_until_its_first_success():
    from aepilco_sym.learning.loop import explores
    cfg = LearnerConfig(stuck_explore=0.1)
    flat = [_rec(0, math.nan, math.nan)] + [_rec(k, 58.2, 58.1) for k in (1, 2, 3)]
    assert explores(flat, cfg) and not explores(flat[:3], cfg)
    # once stuck it keeps exploring, even when the exploring trials lowered J a lot
    assert explores(flat + [_rec(4, 58.2, 40.0, alpha=0.007)], cfg)
    assert not explores(flat + [_rec(4, 58.2, 40.0, True, alpha=0.007)], cfg)  # solved
    once = LearnerConfig(stuck_explore=0.1, stuck_explore_once=True)
    explored = _rec(4, 52.2, 52.1, alpha=0.007)
    assert explores(flat, once) and not explores(flat + [explored], once)  # exploit next
    assert explores(flat + [explored, _rec(5, 58.2, 58.1)], once)  # still stuck: explore
    assert not explores(flat, LearnerConfig())  # off by default
    assert not explores(flat, dataclasses.replace(cfg, method="aepilco", alpha=0.1))
    with pytest.raises(ValueError, match="stuck_explore must be > 0, got 0"):
        LearnerConfig(stuck_explore=0.0)
    with pytest.raises(ValueError, match="stuck_explore's information-gain term"):
        LearnerConfig(stuck_explore=0.1, c_objective=True)


def test_the_exploring_trials_of_a_stuck_run_record_their_term_and_weight():
    # every failed trial counts as stuck (rtol 10), after one trial: trial 2 explores
    cfg = LearnerConfig(trials=2, max_iter=3, n_centres=5, stuck_trials=1, stuck_rtol=10.0,
                        stuck_explore=0.1, gp_max_iter=20)
    recs = list(learn(CARTPOLE, cfg))
    assert not recs[1].success
    assert (recs[1].exploration, recs[1].alpha) == ("paper", 0.0)
    assert recs[2].exploration == "info-gain" and recs[2].alpha > 0
    assert "fresh" not in recs[2].opt_status  # explores instead of starting afresh
    assert np.isclose(recs[2].J, recs[2].J_cost + recs[2].J_explore)


def test_the_stuck_rule_is_on_but_not_for_folders_written_before():
    assert LearnerConfig().stuck_trials == 3
    old = LearnerConfig().to_dict()
    del old["stuck_trials"]
    assert LearnerConfig.from_dict(old).stuck_trials is None
    with pytest.raises(ValueError, match="stuck_trials must be an integer >= 0, got -1"):
        LearnerConfig(stuck_trials=-1)
    with pytest.raises(ValueError, match="stuck_rtol must be"):
        LearnerConfig(stuck_rtol=-0.1)


def test_a_search_that_makes_progress_is_not_repeated():
    from aepilco_sym.learning.loop import _search
    obj = _FlatFarAway()
    res = _search(obj, np.full(3, 0.5), LearnerConfig(max_iter=20), CARTPOLE, 1, None)
    assert res.J < res.J0 and "fresh" not in res.status
    assert obj.calls == res.n_eval  # one search only


class _Rosenbrock:
    """A valley that a few line searches do not finish: every search uses its whole budget."""

    def value_and_grad(self, x):
        a, b = x[1:] - x[:-1] ** 2, 1 - x[:-1]
        g = np.zeros_like(x)
        g[:-1] = -400 * x[:-1] * a - 2 * b
        g[1:] += 200 * a
        return float(100 * a @ a + b @ b), g


def test_the_budget_ramp_grows_the_search_with_the_trials():
    from aepilco_sym.learning.loop import _search
    cfg = LearnerConfig(max_iter=150, budget_ramp=8)
    assert [cfg.search_budget(k) for k in (1, 2, 7, 8, 20)] == [19, 38, 132, 150, 150]
    assert LearnerConfig().search_budget(1) == 150  # no ramp: the whole budget at once
    for bad in (0, 2.5):
        with pytest.raises(ValueError, match="budget_ramp"):
            LearnerConfig(budget_ramp=bad)
    cfg = LearnerConfig(max_iter=40, budget_ramp=4)
    x0 = np.full(6, -1.5)
    used = [_search(_Rosenbrock(), x0, cfg, CARTPOLE, k, None).n_iter for k in (1, 3, 4, 9)]
    assert used == [10, 30, 40, 40]


def test_noisy_input_is_the_default_but_not_for_folders_written_before():
    assert LearnerConfig().noisy_input is True
    old = LearnerConfig(noisy_input=False).to_dict()
    del old["noisy_input"]  # a config.json from before the setting (or its default) existed
    assert LearnerConfig.from_dict(old).noisy_input is False
    assert LearnerConfig.from_dict(LearnerConfig().to_dict()).noisy_input is True


def test_noisy_input_goes_with_the_generated_c_objective():
    cfg = LearnerConfig(noisy_input=True, c_objective=True)
    assert cfg.noisy_input is True and cfg.c_objective is True


def test_the_same_run_with_one_or_two_blas_threads():
    """Same seed, same numbers whatever BLAS's thread count: multi-threaded LAPACK rounds
    differently with each count, so the learner keeps its own BLAS work on one thread. At
    N = 240 the GP's Cholesky and inverse differ in the last bits between 1 and 2 threads."""
    from threadpoolctl import threadpool_limits

    from aepilco_sym.gp.model import gp_from_hyp

    cfg = LearnerConfig(trials=1, n_random=6, max_iter=3, n_centres=5, seed=3)
    runs = []
    for n in (2, 1):
        with threadpool_limits(n):
            runs.append(list(learn(CARTPOLE, cfg)))
    (a0, a1), (b0, b1) = runs
    assert a1.n_train == 240
    assert np.array_equal(a1.theta, b1.theta) and a1.J == b1.J
    assert np.array_equal(a1.pred_cost, b1.pred_cost)
    rng = np.random.default_rng(0)  # the GP built from hyperparameters alone (replay)
    X, Y = rng.standard_normal((300, 6)), rng.standard_normal((300, 4))
    hyp = np.vstack([np.zeros((6, 4)), np.zeros((1, 4)), np.full((1, 4), -2.0)])
    gps = []
    for n in (2, 1):
        with threadpool_limits(n):
            gps.append(gp_from_hyp(X, Y, hyp))
    assert np.array_equal(gps[0].beta, gps[1].beta)
    assert np.array_equal(gps[0].iK_stacked(), gps[1].iK_stacked())
