"""The exploration modes in the learner: the 'auto' weight's rule, the settings' checks, and
what a run records (mode, alpha, both parts of J), replayed from its folder."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aepilco_sym import cli
from aepilco_sym.learning import LearnerConfig
from aepilco_sym.learning.auto_alpha import auto_alpha
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.runs import load_trials, read_run, replay_trial, run_to_folder

FAST = {"max_iter": 3, "n_centres": 5, "optimizer": "lbfgsb"}


def test_auto_rule():
    parts = {"cost": 30.0, "info": np.array([1.0, 2.0, 3.0])}
    assert auto_alpha(parts, "info-gain", 0.1, 0) == pytest.approx(0.1 * 30 / 6)
    assert auto_alpha(parts, "info-gain", 0.1, 2) == pytest.approx(0.1 * 30 / 6 / 4)
    assert auto_alpha(parts, "normalised", 0.2, 0) == pytest.approx(0.2 * 30)
    assert auto_alpha({"cost": 30.0, "info": np.zeros(3)}, "info-gain", 0.1, 0) == 0.0
    with pytest.raises(ValueError, match="not finite"):
        auto_alpha({"cost": math.nan, "info": np.ones(3)}, "info-gain", 0.1, 0)
    with pytest.raises(ValueError, match="'normalised' or 'info-gain'"):
        auto_alpha(parts, "paper", 0.1, 0)


@pytest.mark.parametrize("bad", [
    {"method": "aepilco", "alpha": "auto"},  # the paper's term keeps the paper's weights
    {"alpha": "auto", "exploration": "info-gain"},  # PILCO
    {"method": "aepilco", "alpha": "fast", "exploration": "info-gain"},
    {"method": "aepilco", "alpha": "auto", "exploration": "info-gain", "alpha_decay": 0.1},
    {"method": "aepilco", "alpha": "auto", "exploration": "info-gain", "auto_fraction": 0},
    {"exploration": "curiosity"},
    {"method": "aepilco", "alpha": 0.1, "exploration": "info-gain", "literal_sign": True},
    {"method": "aepilco", "alpha": 0.1, "exploration": "normalised", "c_objective": True},
])
def test_bad_exploration_settings_are_refused(bad):
    with pytest.raises(ValueError):
        LearnerConfig(**bad)


def test_an_auto_info_gain_run_records_its_weight_and_both_parts(tmp_path):
    out = tmp_path / "run"
    cfg = LearnerConfig(method="aepilco", alpha="auto", exploration="info-gain", trials=2,
                        seed=4, **FAST)
    recs = run_to_folder(CARTPOLE, cfg, out, plots=False, eval_starts=0)
    assert read_run(out).config == cfg  # 'auto' survives config.json
    for k in (1, 2):
        rec, rp = load_trials(out)[k], replay_trial(out, k)
        assert rec.exploration == "info-gain" and rec.alpha > 0
        # the weight is the rule's, from the start policy's prediction
        parts0 = rp.objective.with_alpha(0.0).breakdown(rp.start)
        solved = sum(r.success for r in recs[1:k])
        assert rec.alpha == pytest.approx(auto_alpha(parts0, "info-gain", 0.1, solved),
                                          rel=1e-12)
        assert rec.J_cost + rec.J_explore == pytest.approx(rec.J, rel=1e-12)
        assert rec.J_explore == pytest.approx(-rec.alpha * rec.pred_info.sum(), rel=1e-12)
        assert rec.pred_info.shape == (CARTPOLE.horizon,) and np.all(rec.pred_info >= 0)
        assert rp.objective.value(rec.theta) == pytest.approx(rec.J, rel=1e-12)
    summary_only = load_trials(out, arrays=False)[2]  # the repository's copy has them too
    assert summary_only.J_explore == recs[2].J_explore
    np.testing.assert_array_equal(summary_only.pred_info, recs[2].pred_info)


def test_a_normalised_run_starts_each_search_at_its_cost(tmp_path):
    out = tmp_path / "run"
    cfg = LearnerConfig(method="aepilco", alpha=0.5, exploration="normalised", trials=1,
                        seed=1, **FAST)
    rec = run_to_folder(CARTPOLE, cfg, out, plots=False, eval_starts=0)[1]
    rp = replay_trial(out, 1)
    start = rp.objective.breakdown(rp.start)
    assert start["explore"] == pytest.approx(0.0, abs=1e-12)
    assert rec.J0 == pytest.approx(start["cost"], rel=1e-12)


def test_the_command_takes_the_exploration_settings(tmp_path):
    out = tmp_path / "run"
    args = ["run", "cartpole", "--method", "aepilco", "--alpha", "auto", "--exploration",
            "info-gain", "--auto-fraction", "0.05", "--trials", "1", "--max-iter", "2",
            "--n-centres", "5", "--no-plots", "--eval-starts", "0", "--out", str(out)]
    assert cli.main(args) == 0
    cfg = read_run(out).config
    assert (cfg.alpha, cfg.exploration, cfg.auto_fraction) == ("auto", "info-gain", 0.05)
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "cartpole", "--method", "aepilco", "--alpha", "auto",
                  "--out", str(tmp_path / "x")])  # auto with the paper's term
    assert exc.value.code == 2 and not (tmp_path / "x").exists()
