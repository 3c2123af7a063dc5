"""A constrained run end to end: its settings round-trip through config.json, a short run
records the predicted margins and the real violations in trials.jsonl and the .npz, folders
written before reading as unconstrained, and the figure of the constrained state."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from aepilco_sym import cli
from aepilco_sym.learning import LearnerConfig, learn
from aepilco_sym.learning.records import band_exits, rollout_violations
from aepilco_sym.plant import Rollout
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.runs import folder, runner
from aepilco_sym.runs.replay import replay_trial

FAST = {"max_iter": 3, "n_centres": 5}
TRACK = (("x", -0.2, 0.2),)


def huber(v) -> float:
    """sum h(v), h(v) = v^2 for v <= 1 and 2 v - 1 beyond (objective/constraints.py)."""
    v = np.asarray(v, float)
    return float(np.sum(np.where(v <= 1, v**2, 2 * v - 1)))


def test_constraint_settings_round_trip_through_json():
    cfg = LearnerConfig(constraints=[["x", -0.2, 0.2], [[1, 0, 0, 0, 0.5, 0], -1, 1, "tip"]],
                        risk=0.1, penalty_weight=30.0, optimizer="ipopt")
    assert cfg.constraints == (("x", -0.2, 0.2), ((1.0, 0.0, 0.0, 0.0, 0.5, 0.0), -1.0, 1.0,
                                                  "tip"))
    back = LearnerConfig.from_dict(json.loads(json.dumps(cfg.to_dict())))
    assert back == cfg and back.to_dict() == cfg.to_dict()
    old = {k: v for k, v in cfg.to_dict().items()
           if k not in ("constraints", "risk", "penalty_weight")}
    assert LearnerConfig.from_dict(old) == LearnerConfig(optimizer="ipopt")  # older folders


@pytest.mark.parametrize("kw, match", [
    ({"risk": 0.5}, r"risk must be a number in \(0, 0.5\)"),
    ({"risk": 0.0}, r"risk must be a number in \(0, 0.5\)"),
    ({"constraints": (("x", 1.0, -1.0),)}, "lo must be below hi"),
    ({"constraints": "x:-1:1"}, "constraints must be a sequence"),
    ({"penalty_weight": -1.0}, "penalty_weight must be >= 0"),
    ({"constraints": TRACK, "c_objective": True}, "C objective has no constraints"),
])
def test_bad_constraint_settings_are_named(kw, match):
    with pytest.raises(ValueError, match=match):
        LearnerConfig(**kw)


def test_an_unknown_state_is_named_before_the_run_starts(tmp_path):
    cfg = LearnerConfig(trials=1, constraints=(("q", -1, 1),), **FAST)
    with pytest.raises(ValueError, match="unknown state 'q'; the states are x, xd, thd, th"):
        next(learn(CARTPOLE, cfg))
    with pytest.raises(ValueError, match="unknown state 'q'"):
        runner.run_to_folder(CARTPOLE, cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_the_systems_own_constraints_apply_unless_the_run_gives_its_own():
    fenced = dataclasses.replace(CARTPOLE, constraints=TRACK)
    assert LearnerConfig().constraint_set(fenced).labels == ("x",)
    assert LearnerConfig(constraints=()).constraint_set(fenced) is None
    assert LearnerConfig().constraint_set(CARTPOLE) is None
    assert "constraints" not in CARTPOLE.settings()  # folders saved before still match
    assert fenced.settings()["constraints"] == [["x", -0.2, 0.2]]
    with pytest.raises(ValueError, match="Problem 'cartpole': constraint .* unknown state"):
        dataclasses.replace(CARTPOLE, constraints=(("v", 0, 1),))


def test_band_exits_count_the_steps_outside_the_predicted_band():
    cs = CARTPOLE.constraint_set((("x", -1.0, 1.0), ("xd", -5.0, 5.0)))
    x = np.zeros((5, 4))
    x[1:, 0] = [0.0, 0.25, -0.31, 0.9]  # x_1..x_4 against a band 0 +- 2 * 0.15 = 0.3
    x[1:, 1] = [1.0, 1.0, 1.0, 1.0]  # xd exactly on its band's mean: never outside
    roll = Rollout(x, x, np.zeros((4, 1)), np.zeros(5))
    mean = np.array([[0.0] * 4, [1.0] * 4])
    std = np.full((2, 4), 0.15)
    assert band_exits(cs, CARTPOLE, roll, mean, std, 2.0).tolist() == [2, 0]
    assert band_exits(cs, CARTPOLE, roll, mean, std, 1.0).tolist() == [3, 0]  # 0.25 > 0.15


@pytest.mark.parametrize("optimizer", ["ipopt", "bfgs-wp"])
def test_a_short_constrained_run_records_margins_and_violations(tmp_path, optimizer, capsys):
    out = tmp_path / optimizer
    cfg = LearnerConfig(trials=2, constraints=TRACK, risk=0.05, optimizer=optimizer, **FAST)
    recs = runner.run_to_folder(CARTPOLE, cfg, out)
    assert (out / "constraints_latest.png").exists()
    H = CARTPOLE.horizon
    cs = CARTPOLE.constraint_set(TRACK)
    for r in recs:
        count, worst = rollout_violations(cs, CARTPOLE, r.rollouts)
        x = r.rollouts[-1].x_true[1:, 0]
        assert r.real_violations.tolist() == [int(np.sum(np.abs(x) > 0.2))] == count.tolist()
        assert r.real_violation_max[0] == pytest.approx(max(0.0, np.abs(x).max() - 0.2))
        assert worst[0] == r.real_violation_max[0]
        if r.trial == 0:
            assert r.pred_margin is None and r.real_band_exits is None
            continue
        # the calibration count: steps whose true x left the predicted mean +- z std
        off = np.abs(x - r.pred_con_mean[0]) > 1.959964 * r.pred_con_std[0]
        assert r.real_band_exits.tolist() == [int(np.sum(off))]
        assert r.pred_margin.shape == r.pred_con_mean.shape == r.pred_con_std.shape == (1, H)
        assert np.all(np.isfinite(r.pred_margin)) and np.all(r.pred_con_std > 0)
        # the margin is the nearer bound's, less z std (smoothed by at most 1 % of 0.2)
        exact = 0.2 - np.abs(r.pred_con_mean) - 1.959964 * r.pred_con_std
        assert np.all(r.pred_margin <= exact + 1e-12) and np.all(r.pred_margin > exact - 2e-3)
        assert r.opt_feasible == bool(np.min(r.pred_margin) >= 0)
        assert (r.opt_restored is None) == (optimizer != "ipopt")
        assert r.penalty == pytest.approx(huber(np.maximum(-r.pred_margin / 0.2, 0)))
    for arrays in (True, False):  # the .npz and trials.jsonl alone say the same
        back = folder.load_trials(out, arrays=arrays)
        for a, b in zip(back, recs, strict=True):
            for name in folder.CONSTRAINT_ARRAYS:
                x, y = getattr(a, name), getattr(b, name)
                assert (x is None and y is None) or np.array_equal(x, y), name
            assert a.real_violations.dtype.kind == "i"
            assert a.trial == 0 or a.real_band_exits.dtype.kind == "i"
            for name in folder.CONSTRAINT_SCALARS:
                assert getattr(a, name) == getattr(b, name), name
    assert folder.read_run(out).config == cfg
    assert cli.main(["eval", str(out), "--starts", "3", "--no-plots"]) == 0
    assert "and leaves the constraints from" in capsys.readouterr().out
    ev = json.loads((out / "eval.json").read_text())
    assert 0 <= ev["n_outside"] <= 3 and ev["steps_outside"] >= ev["n_outside"]
    rp = replay_trial(out, 2)  # the trial's constrained search, rebuilt from the folder
    assert rp.objective.constraints == cs and rp.objective.penalty == cfg.penalty_weight
    np.testing.assert_allclose(rp.objective.breakdown(recs[2].theta)["margin"],
                               recs[2].pred_margin, rtol=1e-9, atol=1e-12)


def test_a_folder_without_constraints_reads_as_before(tmp_path):
    out = tmp_path / "plain"
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1, **FAST), out, plots=False)
    line = json.loads((out / "trials.jsonl").read_text().splitlines()[1])
    assert line["pred_margin"] is None and line["real_violations"] is None
    for name in (*folder.CONSTRAINT_ARRAYS, *folder.CONSTRAINT_SCALARS):  # saved before
        line.pop(name)
    (out / "trials.jsonl").write_text(
        (out / "trials.jsonl").read_text().splitlines()[0] + "\n" + json.dumps(line) + "\n")
    for arrays in (True, False):
        r = folder.load_trials(out, arrays=arrays)[1]
        assert r.pred_margin is None and r.real_violations is None and r.opt_feasible is None
