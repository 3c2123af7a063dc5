"""Run folders: resume gives the uninterrupted numbers, other runs are refused untouched,
a folder in use is refused, Ctrl-C keeps the finished trials, figures for any problem."""

from __future__ import annotations

import dataclasses
import json
import logging
import subprocess
import sys
import warnings

import numpy as np
import pytest

from aepilco_sym.learning import LearnerConfig
from aepilco_sym.problems import CARTPOLE, PENDUBOT
from aepilco_sym.runs import folder, runner
from aepilco_sym.runs.plots import animate_rollout

FAST = {"max_iter": 3, "n_centres": 5}


def test_run_folder_and_resume_matches_uninterrupted(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1, **FAST), a)
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=2, **FAST), a)
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=2, **FAST), b, plots=False)
    for f in ("config.json", "trials.jsonl", "trial_000.npz", "trial_002.npz",
              "cost_latest.png", "states_latest.png", "learning_curve.png",
              "rollout_latest.gif"):
        assert (a / f).exists(), f
    cfg = json.loads((a / "config.json").read_text())
    assert cfg["problem"] == "cartpole" and "casadi" in cfg["versions"]
    assert cfg["machine"] == folder.machine() and cfg["machine"]["cpu"]
    saved = folder.read_run(a)
    assert saved.config == LearnerConfig(trials=2, **FAST) and saved.load_problem() == CARTPOLE
    ra, rb = folder.load_trials(a), folder.load_trials(b)
    assert [r.trial for r in ra] == [r.trial for r in rb] == [0, 1, 2]
    for x, y in zip(ra, rb, strict=True):
        assert np.array_equal(x.real_cost, y.real_cost)
        if x.trial:
            assert np.array_equal(x.theta, y.theta) and np.array_equal(x.hyp, y.hyp)
            assert x.J == y.J


def test_config_keeps_the_commit_the_run_was_started_with(tmp_path):
    out = tmp_path / "run"
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1, **FAST), out, plots=False)
    cfg = json.loads((out / "config.json").read_text())
    cfg["git_commit"] = "started-here"  # as if made with another commit
    (out / "config.json").write_text(json.dumps(cfg))
    before = (out / "config.json").read_bytes()
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1, **FAST), out, plots=False)
    assert (out / "config.json").read_bytes() == before  # finished: left as it is
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=2, **FAST), out, plots=False)
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["git_commit"] == "started-here" and cfg["config"]["trials"] == 2
    assert cfg["resumed_with"] == [{"versions": folder.versions(), "machine": folder.machine(),
                                    "git_commit": folder.git_commit()}]
    assert folder.read_run(out).git_commit == "started-here"
    cons = LearnerConfig(trials=1, constraints=(("x", -2.0, 2.0),), **FAST)  # tuples in JSON
    runner.run_to_folder(CARTPOLE, cons, tmp_path / "c", plots=False, eval_starts=0)
    cfg = json.loads((tmp_path / "c" / "config.json").read_text())
    cfg["git_commit"] = "started-here"
    (tmp_path / "c" / "config.json").write_text(json.dumps(cfg))
    before = (tmp_path / "c" / "config.json").read_bytes()
    runner.run_to_folder(CARTPOLE, cons, tmp_path / "c", plots=False, eval_starts=0)
    assert (tmp_path / "c" / "config.json").read_bytes() == before


def test_a_resume_on_another_machine_is_recorded(tmp_path, monkeypatch):
    """Round-off differs between processors, so config.json keeps the machine a run started
    on and lists each other one it was resumed on."""
    out = tmp_path / "run"
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1, **FAST), out, plots=False)
    here = folder.machine()
    other = {"cpu": {"model name": "another CPU"}, "blas": ["openblas 0 Zen"]}
    monkeypatch.setattr(folder, "machine", lambda: other)
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=2, **FAST), out, plots=False)
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["machine"] == here
    assert [r["machine"] for r in cfg["resumed_with"]] == [other]
    assert folder.read_run(out).machines == (folder.cpu_name(here), "another CPU")
    cfg.pop("machine")  # as written before the record
    for r in cfg["resumed_with"]:
        r.pop("machine")
    (out / "config.json").write_text(json.dumps(cfg))
    assert folder.read_run(out).machines == ()


def test_cpu_name_is_model_family_and_model():
    rec = {"cpu": {"model name": "AMD EPYC", "cpu family": "25", "model": "17"}, "blas": []}
    assert folder.cpu_name(rec) == "AMD EPYC 25/17"
    assert folder.cpu_name({"cpu": {"processor": "arm64"}}) == "arm64"


def test_a_summary_only_folder_is_refused_with_a_clear_error(tmp_path):
    """A run kept as a repository keeps it (config.json, trials.jsonl, no .npz) can be
    reported on but not continued: a message says why, and nothing is written."""
    out = tmp_path / "run"
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1, **FAST), out, plots=False)
    for f in out.glob("trial_*.npz"):
        f.unlink()
    before = {f.name: f.read_bytes() for f in out.iterdir()}
    assert [r.trial for r in folder.load_trials(out, arrays=False)] == [0, 1]
    with pytest.raises(folder.RunFolderError, match="trial 0 .* trial_000.npz is missing"):
        runner.run_to_folder(CARTPOLE, LearnerConfig(trials=2, **FAST), out, plots=False)
    assert {f.name: f.read_bytes() for f in out.iterdir()} == before
    res = runner.run_task("cartpole", LearnerConfig(trials=2, **FAST).to_dict(), str(out))
    assert "trial_000.npz is missing" in res["error"]  # a grid reports it and goes on


def test_folder_of_another_run_is_refused_untouched(tmp_path):
    out = tmp_path / "run"
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1, **FAST), out, plots=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(folder.RunFolderError, match="holds a run of 'cartpole'"):
        runner.run_to_folder(PENDUBOT, LearnerConfig(trials=1), out)
    with pytest.raises(folder.RunFolderError,
                       match=r"max_iter: 3 there, 4 now\); continue it .* --resume"):
        runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1, max_iter=4, n_centres=5), out)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(folder.RunFolderError, match="not empty"):
        runner.run_to_folder(CARTPOLE, LearnerConfig(), other)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in other.iterdir()] == ["notes.txt"]
    # when the run ends is not what the run is: a new stop rule (or budget) resumes it
    recs = folder.open_run(out, CARTPOLE, LearnerConfig(trials=3, stop_after_success=1,
                                                        **FAST))
    assert [r.trial for r in recs] == [0, 1]


def test_old_config_json_is_read(tmp_path):
    """Folders written before the system moved out of the config (and kernel/compiled were
    renamed) are still read."""
    (tmp_path / "config.json").write_text(json.dumps(
        {"config": {"problem": "pendubot", "kernel": "graph", "trials": 4}, "versions": {}}))
    saved = folder.read_run(tmp_path)
    assert saved.problem == "pendubot" and saved.problem_source == "pendubot"
    assert saved.config.backend == "graph" and saved.load_problem() == PENDUBOT
    # settings whose default changed since read as the folder had them: off
    assert (saved.config.noisy_input, saved.config.fitc_ramp) == (False, False)


def test_a_changed_builtin_is_not_reloaded_as_the_builtin(tmp_path):
    """A run of a modified cart pole (same name, other horizon) must not resume as the
    built-in one: the folder's stored settings tell them apart."""
    longer = dataclasses.replace(CARTPOLE, horizon=20)
    out = tmp_path / "run"
    runner.run_to_folder(longer, LearnerConfig(trials=1, **FAST), out, plots=False)
    saved = folder.read_run(out)
    assert saved.problem_source == "cartpole" and saved.problem_settings["horizon"] == 20
    with pytest.raises(folder.RunFolderError, match="differs in horizon"):
        saved.load_problem()
    own = dataclasses.replace(CARTPOLE, name="mine", ode=lambda x, u: CARTPOLE.ode(x, u))
    runner.run_to_folder(own, LearnerConfig(trials=1, **FAST), tmp_path / "own", plots=False)
    with pytest.raises(folder.RunFolderError, match="passed as a Python object"):
        folder.read_run(tmp_path / "own").load_problem()


def test_a_run_in_use_is_refused(tmp_path):
    out = tmp_path / "run"
    cfg = LearnerConfig(trials=1, **FAST)
    folder.open_run(out, CARTPOLE, cfg)
    # another process holds the folder's lock (flock is per open file, so use a process)
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time\nfrom aepilco_sym.runs import folder\n"
        f"with folder.run_lock({str(out)!r}):\n    print('held', flush=True)\n"
        "    sys.stdin.readline()")], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    saved = json.loads((out / "config.json").read_text())
    (out / "config.json").write_text(json.dumps(saved | {"marker": 1}))  # a rewrite drops it
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(folder.RunBusyError, match="another process"):
            runner.run_to_folder(CARTPOLE, cfg, out, plots=False)
        assert runner.run_task("cartpole", cfg.to_dict(), str(out)) == {"out": str(out),
                                                                          "busy": True}
        assert not (out / "trials.jsonl").exists()
        assert json.loads((out / "config.json").read_text())["marker"] == 1  # not rewritten
    finally:
        holder.communicate("\n", timeout=30)
    assert [r.trial for r in runner.run_to_folder(CARTPOLE, cfg, out, plots=False)] == [0, 1]


def test_ctrl_c_keeps_finished_trials(tmp_path, monkeypatch):
    real_learn = runner.learn

    def interrupted(problem, config, history=(), progress=None, collect=None):
        gen = real_learn(problem, config, history=history, progress=progress, collect=collect)
        yield next(gen)  # the random rollouts finish
        yield next(gen)  # trial 1 finishes
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "learn", interrupted)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        runner.run_to_folder(CARTPOLE, LearnerConfig(trials=3, **FAST), out, plots=False)
    assert [r.trial for r in folder.load_trials(out)] == [0, 1]
    monkeypatch.setattr(runner, "learn", real_learn)
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=2, **FAST), out, plots=False)
    assert [r.trial for r in folder.load_trials(out)] == [0, 1, 2]


def test_a_run_that_fails_at_once_leaves_no_folder(tmp_path, monkeypatch):
    def broken(problem, config, history=(), progress=None, collect=None):
        raise RuntimeError("boom")
        yield

    monkeypatch.setattr(runner, "learn", broken)
    out = tmp_path / "new"
    with pytest.raises(RuntimeError, match="boom"):
        runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1), out)
    assert not out.exists()


def test_an_uncreatable_folder_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(folder.RunFolderError, match="cannot create the run folder"):
        runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1), blocker / "sub" / "run")


def test_figures_for_a_problem_without_a_drawing(tmp_path, caplog):
    """No draw: every figure but the animation; with draw, the animation warns about nothing
    (it used to log matplotlib's 'Ignoring fixed x limits ...' at the end of every run)."""
    mine = dataclasses.replace(CARTPOLE, name="undrawn", draw=None)
    out = tmp_path / "run"
    recs = runner.run_to_folder(mine, LearnerConfig(trials=1, **FAST), out)
    names = {p.name for p in out.iterdir()}
    assert {"cost_latest.png", "states_latest.png", "learning_curve.png"} <= names
    assert "rollout_latest.gif" not in names
    with pytest.raises(ValueError, match="no draw function"):
        animate_rollout(recs[-1], mine, tmp_path / "x.gif")
    with warnings.catch_warnings(), caplog.at_level(logging.WARNING, logger="matplotlib"):
        warnings.simplefilter("error")
        for p in (CARTPOLE, PENDUBOT):
            animate_rollout(recs[-1] if p is CARTPOLE else _pendubot_like(recs[-1]), p,
                            tmp_path / f"{p.name}.gif")
    assert [r.getMessage() for r in caplog.records if r.name.startswith("matplotlib")] == []


def _pendubot_like(rec):
    """The cart-pole record's rollout read as pendubot states (the drawing only needs x)."""
    r = rec.rollouts[-1]
    x = np.column_stack([r.x_true[:, 2], r.x_true[:, 2], r.x_true[:, 3], -r.x_true[:, 3]])
    return dataclasses.replace(rec, rollouts=[dataclasses.replace(r, x_true=x)])


def test_the_rollout_source_is_part_of_the_run(tmp_path):
    from aepilco_sym.plant import simulator

    out, cfg = tmp_path / "run", LearnerConfig(trials=1, **FAST)
    collect = simulator(CARTPOLE)  # any source; the folder records the id it is given
    for kwargs in ({"collect": collect}, {"env_id": "some/Env-v0"},
                   {"collect": collect, "env_id": ""}):
        with pytest.raises(ValueError, match="collect and env_id together|env_id must be"):
            runner.run_to_folder(CARTPOLE, cfg, out, plots=False, **kwargs)
    assert not out.exists()
    runner.run_to_folder(CARTPOLE, cfg, out, plots=False, collect=collect,
                         env_id="some/Env-v0")
    assert folder.read_run(out).env == "some/Env-v0"
    folder.check_run(out, CARTPOLE, cfg, "some/Env-v0")  # the same run: free to continue
    with pytest.raises(folder.RunFolderError, match="holds a run on the environment "
                       "some/Env-v0, not on the built-in plant"):
        folder.check_run(out, CARTPOLE, cfg)
    with pytest.raises(folder.RunFolderError, match="not on the environment other/Env-v0"):
        folder.check_run(out, CARTPOLE, cfg, "other/Env-v0")


def test_a_branch_continues_from_the_first_trials_with_its_own_settings(tmp_path):
    """branch_run: trials 0..k-1 of a run, then the branch's own settings; the same as a run
    that had those settings from the start when they act only from trial k on."""
    from aepilco_sym.runs.branch import branch_run

    base = LearnerConfig(trials=2, **FAST)
    other = dataclasses.replace(base, max_iter=4)  # acts from trial 1 on (trial 0: random)
    src, dst, whole = tmp_path / "src", tmp_path / "dst", tmp_path / "whole"
    runner.run_to_folder(CARTPOLE, base, src, plots=False, eval_starts=0)
    assert branch_run(src, dst, 1, other) == 1
    assert folder.read_run(dst).config == other
    assert [r.trial for r in folder.load_trials(dst)] == [0]
    runner.run_to_folder(CARTPOLE, other, dst, plots=False, eval_starts=0)
    runner.run_to_folder(CARTPOLE, other, whole, plots=False, eval_starts=0)
    got, want = folder.load_trials(dst), folder.load_trials(whole)
    assert [r.J for r in got[1:]] == [r.J for r in want[1:]]  # trial 0: random, J NaN
    assert np.array_equal(got[-1].theta, want[-1].theta)
    with pytest.raises(folder.RunFolderError, match="exists"):
        branch_run(src, dst, 1, other)
    (src / "trial_001.npz").unlink()
    with pytest.raises(folder.RunFolderError, match="trial_001.npz missing"):
        branch_run(src, tmp_path / "new", 2, other)
    assert not (tmp_path / "new").exists()
