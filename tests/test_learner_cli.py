"""The learning loop and the aepilco command: records, resume, bad input, interruption."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aepilco_sym import cli, runio
from aepilco_sym.learner import LearnerConfig, SuccessRule, learn, trials_to_success

FAST = ["--max-iter", "3", "--n-centres", "5"]


def run_cli(args):
    """cli.main's return code, or argparse's exit code."""
    try:
        return cli.main(args)
    except SystemExit as exc:
        return exc.code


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
    assert LearnerConfig().alpha_at(3) == 0.0
    assert LearnerConfig(method="aepilco").alpha_at(1) == 0.3  # the paper's cart-pole value
    cfg = LearnerConfig(method="aepilco", alpha=0.1, alpha_decay=0.2)
    assert math.isclose(cfg.alpha_at(2), 0.1 * math.exp(-0.4))
    for bad in ({"alpha": float("nan")}, {"alpha_decay": -1.0}, {"trials": 0},
                {"problem": "cartpol"}, {"optimizer": "sgd"}, {"method": "ppo"}):
        with pytest.raises(ValueError):
            LearnerConfig(**bad)


def test_trials_to_success():
    class R:
        def __init__(self, k, s):
            self.trial, self.success = k, s
    recs = [R(0, False), R(1, False), R(2, True), R(3, True)]
    assert trials_to_success(recs) == (2, True)
    assert trials_to_success(recs + [R(4, False)]) == (2, False)
    assert trials_to_success(recs[:2]) == (None, False)


def test_stop_after_success_ends_the_run():
    from types import SimpleNamespace as R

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
    assert list(learn(LearnerConfig(trials=5, stop_after_success=0), history=history)) == []


def test_learn_records_shapes():
    cfg = LearnerConfig(trials=1, max_iter=3, n_centres=5, seed=1)
    recs = list(learn(cfg))
    assert [r.trial for r in recs] == [0, 1]
    r = recs[1]
    assert r.n_train == 40 and r.pred_cost.shape == r.real_cost.shape == (40,)
    assert r.final_state.shape == (4,) and r.theta.shape == (5 * 5 + 5 + 5,)
    assert r.hyp.shape == (8, 4) and r.Xu is None
    assert np.all(r.pred_cost_std >= 0) and r.t_opt > 0 and r.opt_evals >= 1
    assert np.allclose(r.real_cost, r.rollouts[0].cost[1:])


def test_run_folder_and_resume_matches_uninterrupted(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--out", str(a)]) == 0
    assert run_cli(["run", "cartpole", "--trials", "2", *FAST, "--out", str(a)]) == 0
    assert run_cli(["run", "cartpole", "--trials", "2", *FAST, "--out", str(b),
                    "--no-plots"]) == 0
    for f in ("config.json", "trials.jsonl", "trial_000.npz", "trial_002.npz",
              "cost_latest.png", "states_latest.png", "learning_curve.png",
              "rollout_latest.gif"):
        assert (a / f).exists(), f
    cfg = json.loads((a / "config.json").read_text())
    assert cfg["config"]["problem"] == "cartpole" and "casadi" in cfg["versions"]
    ra, rb = runio.load_trials(a), runio.load_trials(b)
    assert [r.trial for r in ra] == [r.trial for r in rb] == [0, 1, 2]
    for x, y in zip(ra, rb, strict=True):
        assert np.array_equal(x.real_cost, y.real_cost)
        if x.trial:
            assert np.array_equal(x.theta, y.theta) and np.array_equal(x.hyp, y.hyp)
            assert x.J == y.J
    # --resume extends with the folder's own settings
    assert run_cli(["run", "cartpole", "--resume", str(b), "--trials", "3"]) == 0
    assert [r.trial for r in runio.load_trials(b)] == [0, 1, 2, 3]


@pytest.mark.parametrize("args", [
    ["run", "cartpol"],
    ["run", "cartpole", "--method", "aepilco", "--alpha", "nan"],
    ["run", "cartpole", "--method", "aepilco", "--alpha", "inf"],
    ["run", "cartpole", "--method", "aepilco", "--alpha-decay", "-0.5"],
    ["run", "cartpole", "--method", "aepilco", "--alpha-decay", "fast"],
    ["run", "cartpole", "--trials", "0"],
    ["run", "cartpole", "--trials", "-3"],
    ["run", "cartpole", "--stop-after-success", "-1"],
])
def test_bad_arguments_exit_2(args, tmp_path):
    assert run_cli([*args, "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()


def test_folder_of_another_run_is_refused_untouched(tmp_path):
    out = tmp_path / "run"
    assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--out", str(out),
                    "--no-plots"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert run_cli(["run", "pendubot", "--trials", "1", "--out", str(out)]) == 2
    assert run_cli(["run", "cartpole", "--trials", "1", "--max-iter", "4", "--n-centres", "5",
                    "--out", str(out)]) == 2
    assert run_cli(["run", "pendubot", "--resume", str(out)]) == 2
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert run_cli(["run", "cartpole", "--out", str(other)]) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in other.iterdir()] == ["notes.txt"]
    # when the run ends is not what the run is: a new stop rule (or budget) resumes it
    recs = runio.open_run(out, LearnerConfig(trials=3, max_iter=3, n_centres=5,
                                             stop_after_success=1))
    assert [r.trial for r in recs] == [0, 1]


def test_a_run_in_use_is_refused(tmp_path):
    import subprocess
    import sys

    from aepilco_sym import runner

    out = tmp_path / "run"
    cfg = LearnerConfig(trials=1, max_iter=3, n_centres=5)
    runio.open_run(out, cfg)
    # another process holds the folder's lock (flock is per open file, so use a process)
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time\nfrom aepilco_sym import runio\n"
        f"with runio.run_lock({str(out)!r}):\n    print('held', flush=True)\n"
        "    sys.stdin.readline()")], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    saved = json.loads((out / "config.json").read_text())
    (out / "config.json").write_text(json.dumps(saved | {"marker": 1}))  # a rewrite drops it
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(runio.RunBusyError, match="another process"):
            runner.run_to_folder(cfg, out, plots=False)
        assert runner.run_task(cfg.to_dict(), str(out)) == {"out": str(out), "busy": True}
        assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--out", str(out)]) == 2
        assert not (out / "trials.jsonl").exists()
        assert json.loads((out / "config.json").read_text())["marker"] == 1  # not rewritten
    finally:
        holder.communicate("\n", timeout=30)
    assert [r.trial for r in runner.run_to_folder(cfg, out, plots=False)] == [0, 1]


def test_ctrl_c_keeps_finished_trials(tmp_path, monkeypatch):
    from aepilco_sym import runner

    real_learn = runner.learn

    def interrupted(config, history=(), progress=None):
        gen = real_learn(config, history=history, progress=progress)
        yield next(gen)  # the random rollouts finish
        yield next(gen)  # trial 1 finishes
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "learn", interrupted)
    out = tmp_path / "run"
    assert run_cli(["run", "cartpole", "--trials", "3", *FAST, "--out", str(out),
                    "--no-plots"]) == 130
    assert [r.trial for r in runio.load_trials(out)] == [0, 1]
    monkeypatch.setattr(runner, "learn", real_learn)
    assert run_cli(["run", "cartpole", "--trials", "2", *FAST, "--out", str(out),
                    "--no-plots"]) == 0
    assert [r.trial for r in runio.load_trials(out)] == [0, 1, 2]


def test_list(capsys):
    assert run_cli(["list"]) == 0
    text = capsys.readouterr().out
    for name in ("cartpole", "pendubot", "double_pendulum", "cart_double_pendulum"):
        assert name in text


@pytest.mark.slow
def test_learns_cartpole_swing_up_a_little():
    """End to end: after a few trials the real cost is well below the random rollout's."""
    cfg = LearnerConfig(trials=3, max_iter=60, n_centres=30, seed=0)
    recs = list(learn(cfg))
    random_cost = recs[0].real_cost.sum()
    best = min(r.real_cost.sum() for r in recs[1:])
    assert best < 0.7 * random_cost


@pytest.mark.parametrize("name", ["cartpole", "pendubot", "double_pendulum",
                                  "cart_double_pendulum"])
def test_body_points_tip_matches_cost_geometry(name):
    """The drawing's tip is where the cost says: at the target, c = 0 and the tip is highest."""
    from aepilco_sym.plots import body_points
    from aepilco_sym.problems import get_problem

    p = get_problem(name)
    target = np.asarray(p.cost_target[: p.n_state])
    assert p.cost(target) < 1e-12
    up = body_points(p, target)
    down = body_points(p, p.m0)
    assert up[-1, 1] > 0 > down[-1, 1]


def test_compiled_objective_in_the_loop_and_policy_codegen(tmp_path):
    """--compiled gives the same trial as the in-process objective; codegen policy builds."""
    out_c, out_p = tmp_path / "c", tmp_path / "p"
    assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--compiled", "--no-plots",
                    "--out", str(out_c)]) == 0
    assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--no-plots",
                    "--out", str(out_p)]) == 0
    rc, rp = runio.load_trials(out_c)[-1], runio.load_trials(out_p)[-1]
    assert np.allclose(rc.theta, rp.theta, rtol=1e-6, atol=1e-9)
    assert abs(rc.J - rp.J) < 1e-8 * abs(rp.J)
    assert run_cli(["codegen", "policy", str(out_p), "--compile"]) == 0
    assert list((out_p / "codegen").glob("*.c"))
