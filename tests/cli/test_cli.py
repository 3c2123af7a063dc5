"""The aepilco command: bad input exits 2 leaving nothing behind, resume, list, a user's own
system from a file (the README's example, end to end), and the codegen sub-commands."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from aepilco_sym import cli, native
from aepilco_sym.cli.run import final_summary
from aepilco_sym.runs import folder
from aepilco_sym.runs.replay import replay_trial

FAST = ["--max-iter", "3", "--n-centres", "5", "--no-plots", "--eval-starts", "0"]
README = Path(__file__).resolve().parents[2] / "README.md"


def run_cli(args):
    """cli.main's return code, or argparse's exit code."""
    try:
        return cli.main(args)
    except SystemExit as exc:
        return exc.code


@pytest.mark.parametrize("args", [
    ["run", "cartpol"],
    ["run", "cartpole", "--method", "aepilco", "--alpha", "nan"],
    ["run", "cartpole", "--method", "aepilco", "--alpha", "inf"],
    ["run", "cartpole", "--method", "aepilco", "--alpha-decay", "-0.5"],
    ["run", "cartpole", "--method", "aepilco", "--alpha-decay", "fast"],
    ["run", "cartpole", "--alpha", "0.3"],  # a weight for PILCO
    ["run", "cartpole", "--trials", "0"],
    ["run", "cartpole", "--trials", "-3"],
    ["run", "cartpole", "--stop-after-success", "-1"],
    ["run", "cartpole", "--seed", "-1"],  # was a numpy traceback and a half-made folder
    ["run", "cartpole", "--policy", "linear", "--n-centres", "5"],
    ["run", "nowhere.py:SYSTEM"],
    ["run", "aepilco_sym.problems:NOTHING"],
    ["run", "aepilco_sym.problems:PROBLEMS"],  # not a Problem
    ["run"],
    ["run", "cartpole", "--constraint", "q:-1:1"],
    ["run", "cartpole", "--constraint", "x:1:-1"],
    ["run", "cartpole", "--constraint", "9:-1:1"],
    ["run", "cartpole", "--constraint", "x:-1"],
    ["run", "cartpole", "--constraint", "x:low:1"],
    ["run", "cartpole", "--constraint", "x:-1:1", "--c-objective"],
    ["run", "cartpole", "--risk", "0.5"],
    ["run", "cartpole", "--risk", "0"],
    ["run", "cartpole", "--penalty-weight", "-1"],
])
def test_bad_arguments_exit_2(args, tmp_path, capsys):
    assert run_cli([*args, "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()
    err = capsys.readouterr().err
    assert "error:" in err and "Traceback" not in err


@pytest.mark.parametrize("args, message", [
    (["--constraint", "q:-1:1"], "unknown state 'q'; the states are x, xd, thd, th"),
    (["--constraint", "x:0.2:-0.2"], "LO must be below HI, got LO = 0.2, HI = -0.2"),
    (["--constraint", "x:-0.2:0.2", "--risk", "0.7"], r"--risk must be in \(0, 0.5\)"),
    (["--constraint", "x:-0.2:0.2", "--mc-share", "1"], r"--mc-share must be in \(0, 1\), got '1'"),
    (["--constraint", "x:-0.2:0.2", "--mc-check", "-5"], "--mc-check must be >= 0, got -5"),
    (["--constraint", "x:-0.2:0.2", "--mc-margin", "-1"], "--mc-margin must be >= 0, got '-1'"),
])
def test_bad_constraints_name_the_value(args, message, tmp_path, capsys):
    assert run_cli(["run", "cartpole", *args, "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()
    assert re.search(message, capsys.readouterr().err)


def test_an_unwritable_out_is_a_clear_error(capsys):
    assert run_cli(["run", "cartpole", "--trials", "1", "--out", "/proc/aepilco_x"]) == 2
    assert "cannot create the run folder /proc/aepilco_x" in capsys.readouterr().err


def test_folder_of_another_run_is_refused(tmp_path):
    out = tmp_path / "run"
    assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert run_cli(["run", "pendubot", "--trials", "1", "--out", str(out)]) == 2
    assert run_cli(["run", "cartpole", "--trials", "1", "--max-iter", "4", "--n-centres", "5",
                    "--out", str(out)]) == 2
    assert run_cli(["run", "pendubot", "--resume", str(out)]) == 2
    assert run_cli(["run", "--resume", str(out), "--max-iter", "9"]) == 2  # not resumable
    assert run_cli(["run", "--resume", str(tmp_path / "none")]) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_resume_needs_no_system_and_keeps_the_settings(tmp_path, capsys):
    out = tmp_path / "run"
    assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--seed", "4",
                    "--out", str(out)]) == 0
    assert run_cli(["run", "--resume", str(out), "--trials", "2", "--no-plots"]) == 0
    assert [r.trial for r in folder.load_trials(out)] == [0, 1, 2]
    cfg = folder.read_run(out).config
    assert (cfg.trials, cfg.seed, cfg.max_iter, cfg.n_centres) == (2, 4, 3, 5)
    assert "resuming after trial 1" in capsys.readouterr().out


def test_ctrl_c_exits_130_and_rerun_continues(tmp_path, monkeypatch, capsys):
    from aepilco_sym.runs import runner

    real_learn = runner.learn

    def interrupted(problem, config, history=(), progress=None, collect=None):
        gen = real_learn(problem, config, history=history, progress=progress, collect=collect)
        yield next(gen)
        yield next(gen)
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "learn", interrupted)
    out = tmp_path / "run"
    assert run_cli(["run", "cartpole", "--trials", "3", *FAST, "--out", str(out)]) == 130
    assert "1 finished trials are saved" in capsys.readouterr().err
    monkeypatch.setattr(runner, "learn", real_learn)
    assert run_cli(["run", "cartpole", "--trials", "2", *FAST, "--out", str(out)]) == 0
    assert [r.trial for r in folder.load_trials(out)] == [0, 1, 2]


def test_final_summary_separates_interaction_to_success_from_the_whole_run():
    from types import SimpleNamespace as R

    roll = R(u=np.zeros((40, 1)))
    recs = [R(trial=k, success=k >= 2, rollouts=[roll], t_gp=1.0, t_opt=2.0, t_rollout=0.5)
            for k in range(6)]
    text = final_summary(recs, 0.1)
    assert "trials to success: 2 (stayed solved)" in text
    assert "interaction to success 12.0 s (whole run 24.0 s)" in text
    assert "mean wall time per trial 3.5 s" in text
    none = final_summary([R(**(vars(r) | {"success": False})) for r in recs], 0.1)
    assert "not reached; interaction 24.0 s" in none


def test_list(capsys):
    assert run_cli(["list"]) == 0
    text = capsys.readouterr().out
    for name in ("cartpole", "pendubot", "double_pendulum", "cart_double_pendulum"):
        assert name in text


def readme_system() -> str:
    """The README's 'Your own system' example file."""
    text = README.read_text()
    block = re.search(r"```python\n(# my_pendulum\.py\n.*?)```", text, re.S)
    assert block, "README has no '# my_pendulum.py' example"
    return block.group(1)


def test_a_users_own_system_from_a_file(tmp_path, monkeypatch):
    """The README's example, as a user would run it: a file outside the package."""
    src = tmp_path / "my_pendulum.py"
    src.write_text(readme_system())
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "runs" / "pend"
    assert run_cli(["run", "my_pendulum.py:PENDULUM", "--trials", "1", "--max-iter", "3",
                    "--n-centres", "5", "--out", str(out)]) == 0
    saved = json.loads((out / "config.json").read_text())
    assert saved["problem"] == "pendulum"
    assert saved["problem_source"] == f"{src.resolve()}:PENDULUM"
    assert (out / "rollout_latest.gif").exists()  # the example has a drawing
    recs = folder.load_trials(out)
    assert recs[1].rollouts[0].x_true.shape == (31, 2)
    # resumed from another folder: the stored source finds the file again
    monkeypatch.chdir(Path(__file__).parent)
    assert run_cli(["run", "--resume", str(out), "--trials", "2", "--no-plots"]) == 0
    assert [r.trial for r in folder.load_trials(out)] == [0, 1, 2]
    if native.compiler() is not None:
        assert run_cli(["codegen", "policy", str(out), "--compile"]) == 0


def test_a_system_as_module_attribute(tmp_path):
    out = tmp_path / "run"
    assert run_cli(["run", "aepilco_sym.problems.cartpole:CARTPOLE", "--trials", "1", *FAST,
                    "--out", str(out)]) == 0
    assert folder.read_run(out).problem_source == "aepilco_sym.problems.cartpole:CARTPOLE"


@pytest.mark.skipif(native.compiler() is None, reason="no C compiler")
def test_c_objective_in_the_loop_and_policy_codegen(tmp_path):
    """--c-objective gives the same trial as the in-process objective; codegen policy builds."""
    out_c, out_p = tmp_path / "c", tmp_path / "p"
    assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--c-objective",
                    "--out", str(out_c)]) == 0
    assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--out", str(out_p)]) == 0
    rc, rp = folder.load_trials(out_c)[-1], folder.load_trials(out_p)[-1]
    assert np.allclose(rc.theta, rp.theta, rtol=1e-6, atol=1e-9)
    assert abs(rc.J - rp.J) < 1e-8 * abs(rp.J)
    assert run_cli(["codegen", "policy", str(out_p), "--compile"]) == 0
    assert list((out_p / "codegen").glob("*.c"))


def test_start_mixture_options(tmp_path, capsys):
    out = tmp_path / "run"
    assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--start-mixture", "0.5",
                    "--start-mixture-when", "always", "--out", str(out)]) == 0
    cfg = folder.read_run(out).config
    assert (cfg.start_mixture, cfg.start_mixture_when) == (0.5, "always")
    assert folder.load_trials(out)[1].start_mixture == 0.5
    capsys.readouterr()
    for bad in ("1", "-0.2", "nan"):
        assert run_cli(["run", "cartpole", "--start-mixture", bad, "--out",
                        str(tmp_path / "x")]) == 2
        assert "--start-mixture must be" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_random_rollouts_option(tmp_path, capsys):
    out = tmp_path / "run"
    assert run_cli(["run", "cartpole", "--trials", "1", *FAST, "--random-rollouts", "2",
                    "--no-fresh-start", "--no-noisy-input", "--stuck-trials", "0",
                    "--no-fitc-ramp",
                    "--out", str(out), "--no-plots"]) == 0
    recs = folder.load_trials(out)
    assert folder.read_run(out).config.n_random == 2
    assert folder.read_run(out).config.fresh_start is False
    assert folder.read_run(out).config.stuck_trials == 0
    assert folder.read_run(out).config.noisy_input is False
    assert folder.read_run(out).config.fitc_ramp is False
    # the replayed search sees the same (latent-state) objective
    np.testing.assert_array_equal(replay_trial(out, 1).search().theta, recs[1].theta)
    assert len(recs[0].rollouts) == 2 and recs[1].n_train == 2 * 40
    capsys.readouterr()
    assert run_cli(["run", "--resume", str(out), "--random-rollouts", "3"]) == 2
    assert "not --random-rollouts" in capsys.readouterr().err
    assert run_cli(["run", "--resume", str(out), "--no-fresh-start"]) == 2
    assert "not --no-fresh-start" in capsys.readouterr().err
    assert run_cli(["run", "cartpole", "--random-rollouts", "0", "--out",
                    str(tmp_path / "x")]) == 2
    assert "--random-rollouts must be >= 1, got 0" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
