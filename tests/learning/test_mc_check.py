"""The post-search Monte Carlo check (learning/mc_check.py): its rule on a stand-in whose share
outside is known, and in a short constrained run, where every record says what was kept."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from aepilco_sym.cli.run import _constraint_text
from aepilco_sym.learning import LearnerConfig, learn, mc_check
from aepilco_sym.learning.optimizer import OptimResult
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.runs import folder, runner


@dataclass
class Stand:
    """What mc_checked reads of an objective: its risk, constraints and horizon (share:
    ``shares``)."""

    risk: float
    constraints: object = "track"
    H: int = 40


def _run(shares: dict, risk=0.01, allowed=0.01, feasible=lambda r: True,
         J=lambda k: 10.0 + k, margin=0.15):
    """mc_checked with the share at each risk from ``shares`` and a search whose k-th call
    returns J(k) (default 10 + k) after 5 evaluations."""
    calls = []

    def search(obj, theta0):
        calls.append((obj.risk, theta0.copy()))
        return OptimResult(theta0 + 1, J(len(calls)), [1.0] * 5, "ok", n_iter=2, n_eval=5,
                           J0=99.0, feasible=feasible(obj.risk))

    first = OptimResult(np.zeros(2), 10.0, [1.0] * 5, "ok", n_iter=2, n_eval=5, J0=20.0,
                        feasible=feasible(risk))
    mp = pytest.MonkeyPatch()
    mp.setattr(mc_check, "mc_share", lambda obj, th, n, rng: shares[obj.risk])
    try:
        out = mc_check.mc_checked(first, Stand(risk), 100, allowed, search,
                                  np.random.default_rng(0), margin)
    finally:
        mp.undo()
    return out, calls


def test_it_tightens_until_the_share_is_met_and_warm_starts_each_search():
    out, calls = _run({0.01: 0.2, 0.0025: 0.05, 0.000625: 0.004})
    assert [r for r, _ in calls] == [0.0025, 0.000625]  # risk / 4 per re-search
    assert np.array_equal(calls[1][1], np.ones(2))  # from the policy the last search found
    assert out.risk == out.objective.risk == 0.000625 and out.share == 0.004
    res = out.result
    assert np.array_equal(res.theta, 2 * np.ones(2)) and res.J == 12.0
    assert res.J0 == 20.0  # the trial's warm start, not a re-search's
    assert (res.n_eval, res.n_iter, len(res.history)) == (15, 6, 15)  # all three searches
    assert "0.004 of 100 rollouts outside at per-step risk 0.000625, 2 re-search" in res.status


def test_a_policy_within_the_share_is_kept_as_it_is():
    out, calls = _run({0.01: 0.01})
    assert calls == [] and out.risk == 0.01 and out.result.n_eval == 5


def test_without_success_the_lowest_share_among_feasible_policies_is_kept():
    shares = {0.01: 0.2, 0.0025: 0.03, 0.000625: 0.02, 0.00015625: 0.05}
    out, calls = _run(shares, feasible=lambda r: r != 0.000625)
    assert len(calls) == mc_check.ROUNDS  # then it stops
    assert out.risk == 0.0025 and out.share == 0.03  # 0.02 was found infeasible
    assert out.result.n_eval == 5 * (mc_check.ROUNDS + 1)


def test_a_re_search_that_gives_up_the_task_is_rejected_and_ends_the_tightening():
    margin = 0.15 * 40  # 6 on this horizon
    shares = {0.01: 0.2, 0.0025: 0.05, 0.000625: 0.0}
    out, calls = _run(shares, J=lambda k: 10.0 + (margin - 0.01 if k == 1 else margin + 0.01))
    assert len(calls) == 2  # no third: the second went past the margin
    assert out.risk == 0.0025 and out.share == 0.05  # the rejected one's 0.0 not used
    assert out.result.J == 10.0 + margin - 0.01
    assert out.result.n_eval == 15  # the rejected search's work is counted
    assert "the last, at risk 0.000625, rejected: J 16.01 > 10 + 0.15 H" in out.result.status
    # a rejected first re-search keeps the first policy
    out, calls = _run({0.01: 0.2}, J=lambda k: 40.0)
    assert len(calls) == 1 and out.risk == 0.01 and out.share == 0.2 and out.result.J == 10.0
    # without the guard (margin None) the collapse is kept, as before
    out, calls = _run({0.01: 0.2, 0.0025: 0.0}, J=lambda k: 40.0, margin=None)
    assert len(calls) == 1 and out.share == 0.0 and out.result.J == 40.0


def test_no_check_without_samples_or_constraints():
    first = OptimResult(np.zeros(2), 1.0)
    for n, obj in ((0, Stand(0.01)), (100, Stand(0.01, None))):
        out = mc_check.mc_checked(first, obj, n, 0.01, None, np.random.default_rng(0), 0.15)
        assert out.result is first and out.share is None


def test_a_constrained_run_records_the_check(tmp_path):
    cfg = LearnerConfig(trials=1, max_iter=3, n_centres=5, constraints=(("x", -0.2, 0.2),),
                        mc_check=200, mc_share=0.001)  # the penalty search: cheap
    rec = runner.run_to_folder(CARTPOLE, cfg, tmp_path / "run", plots=False)[-1]
    assert 0 <= rec.mc_outside <= 1
    rounds = round(np.log(cfg.risk / rec.mc_risk) / np.log(mc_check.RISK_STEP))
    assert rec.mc_risk == pytest.approx(cfg.risk / mc_check.RISK_STEP ** rounds)
    assert 0 <= rounds <= mc_check.ROUNDS and "MC check" in rec.opt_status
    assert rounds == mc_check.ROUNDS or rec.mc_outside <= cfg.mc_share
    back = folder.load_trials(tmp_path / "run", arrays=False)[-1]  # trials.jsonl says it too
    assert (back.mc_outside, back.mc_risk) == (rec.mc_outside, rec.mc_risk)
    assert f"MC {rec.mc_outside:.3f} at" in _constraint_text(rec)  # aepilco run's line
    plain = list(learn(CARTPOLE, LearnerConfig(**{**cfg.to_dict(), "mc_check": 0})))[-1]
    assert plain.mc_outside is None and plain.mc_risk is None
    assert "MC" not in _constraint_text(plain)
    old = {k: v for k, v in cfg.to_dict().items() if k != "mc_margin"}
    assert LearnerConfig.from_dict(old).mc_margin is None  # folders from before the guard
    if rounds == 0:
        assert rec.J == plain.J


@pytest.mark.parametrize("kw, word", [({"mc_check": -1}, "mc_check"),
                                      ({"mc_share": 1.0}, "mc_share"),
                                      ({"mc_share": 0.0}, "mc_share"),
                                      ({"mc_margin": -0.1}, "mc_margin"),
                                      ({"mc_margin": float("nan")}, "mc_margin")])
def test_bad_check_settings_are_named(kw, word):
    with pytest.raises(ValueError, match=word):
        LearnerConfig(**kw)
