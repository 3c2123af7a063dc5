"""``aepilco run --env``: aepilco's own id gives the built-in run's records exactly (and
resumes through the env); the README's own environment (a Problem without ODE) learns,
evaluates and resumes; bad input exits 2 with nothing written; a run without --env never
imports gymnasium."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from aepilco_sym.runs import folder

from test_cli import README, run_cli

CART = "aepilco/CartPoleSwingUp-v0"
FAST = ["--max-iter", "3", "--n-centres", "5", "--no-plots", "--eval-starts", "0"]


def _same_records(a, b) -> None:
    assert [r.trial for r in a] == [r.trial for r in b]
    for x, y in zip(a, b, strict=True):
        for rx, ry in zip(x.rollouts, y.rollouts, strict=True):
            for f in ("x_true", "x_obs", "u", "cost"):
                assert np.array_equal(getattr(rx, f), getattr(ry, f)), (x.trial, f)
        assert np.array_equal(x.J, y.J, equal_nan=True) and x.success == y.success
        for f in ("theta", "hyp"):
            assert (getattr(x, f) is None and getattr(y, f) is None) or \
                np.array_equal(getattr(x, f), getattr(y, f)), (x.trial, f)


def test_aepilco_env_gives_the_built_in_records_and_resumes(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run_cli(["run", "cartpole", "--trials", "2", *FAST, "--out", "plant"]) == 0
    assert run_cli(["run", "--env", CART, "--trials", "1", *FAST]) == 0
    out = tmp_path / "runs" / "cartpole-env-pilco-seed0"  # beside the built-in run's name
    saved = json.loads((out / "config.json").read_text())
    assert (saved["env"], saved["problem"], saved["problem_source"]) == (CART, "cartpole",
                                                                         "cartpole")
    assert run_cli(["run", "--resume", str(out), "--trials", "2", "--no-plots"]) == 0
    _same_records(folder.load_trials(out), folder.load_trials(tmp_path / "plant"))
    assert folder.read_run(tmp_path / "plant").env is None
    # a folder of a run through the env is not continued on the built-in plant, nor back
    assert run_cli(["run", "cartpole", "--trials", "3", *FAST, "--out", str(out)]) == 2
    assert run_cli(["run", "--env", CART, "--trials", "3", *FAST, "--out", "plant"]) == 2


def readme_env_system() -> str:
    block = re.search(r"```python\n(# my_linear\.py\n.*?)```", README.read_text(), re.S)
    assert block, "README has no '# my_linear.py' example"
    return block.group(1)


def test_the_readmes_own_environment(tmp_path, monkeypatch, capsys):
    """A Problem without ODE and the environment its file registers, as the README says."""
    (tmp_path / "my_linear.py").write_text(readme_env_system())
    monkeypatch.chdir(tmp_path)
    env_id = "mine/Linear-v0"
    try:
        assert run_cli(["run", "--env", env_id, "my_linear.py:LINEAR", "--trials", "1",
                        "--max-iter", "3", "--n-centres", "5", "--no-plots",
                        "--eval-starts", "3", "--out", "run"]) == 0
        saved = folder.read_run(tmp_path / "run")
        assert saved.env == env_id and saved.load_problem().ode is None
        recs = folder.load_trials(tmp_path / "run")
        H = saved.load_problem().horizon
        assert [r.rollouts[0].x_true.shape for r in recs] == [(H + 1, 2)] * 2
        assert json.loads((tmp_path / "run" / "eval.json").read_text())["n_starts"] == 3
        assert run_cli(["eval", "run", "--starts", "2", "--no-plots"]) == 0  # on the env
        assert run_cli(["run", "--resume", "run", "--trials", "2", "--no-plots",
                        "--eval-starts", "0"]) == 0
        assert [r.trial for r in folder.load_trials(tmp_path / "run")] == [0, 1, 2]
        # without --env the system cannot run: it has no ODE
        assert run_cli(["run", "my_linear.py:LINEAR", "--out", "plain"]) == 2
        assert "has no ODE (ode=None)" in capsys.readouterr().err
        assert not (tmp_path / "plain").exists()
    finally:
        gym.registry.pop(env_id, None)  # the file registered it in this process


@pytest.mark.parametrize(("args", "message"), [
    (["--env", "nope/Nothing-v0"], "cannot make the Gymnasium environment 'nope/Nothing-v0'"),
    (["--env", "no_such_module_xyz:Thing-v0"], "cannot make the Gymnasium environment"),
    (["--env", "Pendulum-v1"],
     r"is not one of aepilco's environments \(aepilco/Cart.*\), so give SYSTEM"),
    (["--env", "Pendulum-v1", "cartpole"], r"observes shape \(3,\), but the Problem"),
    (["--env", CART, "pendubot"], "is the system 'cartpole', not the Problem 'pendubot'"),
    (["--resume", "x", "--env", CART], "only --trials and --stop-after-success may be given, "
                                       "not --env"),
])
def test_bad_env_input_exits_2(args, message, tmp_path, capsys):
    out = tmp_path / "x"
    args = [str(out) if a == "x" else a for a in args]
    assert run_cli(["run", *args, "--trials", "1"] + ([] if "--resume" in args
                                                       else ["--out", str(out)])) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and "Traceback" not in err
    assert not out.exists()


def test_without_gymnasium_env_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "gymnasium", None)  # import gymnasium now fails
    for name in [m for m in sys.modules if m.startswith("aepilco_sym.envs")]:
        monkeypatch.delitem(sys.modules, name)
    assert run_cli(["run", "--env", CART, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "needs gymnasium, which is not installed" in err and "aepilco-sym[gym]" in err
    assert not (tmp_path / "x").exists()


def test_a_run_without_env_never_imports_gymnasium(tmp_path):
    code = ("import sys\n"
            "import aepilco_sym\n"
            "assert 'gymnasium' not in sys.modules, 'import aepilco_sym'\n"
            "from aepilco_sym import cli\n"
            f"rc = cli.main(['run', 'cartpole', '--trials', '1', '--max-iter', '2', "
            f"'--n-centres', '3', '--eval-starts', '2', '--no-plots', "
            f"'--out', {str(tmp_path / 'r')!r}])\n"
            "assert rc == 0 and 'gymnasium' not in sys.modules, 'aepilco run'\n"
            "import aepilco_sym.envs\n"
            "print('gymnasium' in sys.modules)\n")  # the check above can see an import
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip().splitlines()[-1] == "True"
