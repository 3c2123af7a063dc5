"""A learned policy to ship: load_policy from a run folder and from an export folder gives the
run's own actions, the folder is written whole or not at all, bad folders are named, and an
export of format 1 committed to tests/data loads with the actions it had when it was made."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import aepilco_sym
from aepilco_sym import cli
from aepilco_sym.learning import LearnerConfig, TrialRecord
from aepilco_sym.policy import LinearPolicy, RBFPolicy, default_log_lengthscales
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.runs import (
    FORMAT_VERSION,
    PolicyFileError,
    export,
    export_policy,
    folder,
    load_policy,
    load_run_policy,
)

DATA = Path(__file__).resolve().parents[1] / "data"


def fake_run(path, config, thetas):
    """A run folder of CARTPOLE whose controlled trials 1, 2, ... ran ``thetas`` (no
    learning: the records carry only the policy)."""
    folder.open_run(path, CARTPOLE, config)
    nan = np.full(CARTPOLE.horizon, np.nan)
    for k, th in enumerate([None, *thetas]):
        folder.save_trial(path, TrialRecord(k, 0, 0.0, 0.0, 0.0, 0.0, "x", 0, 0, 0.0, 0.0, nan,
                                            nan, nan, np.zeros(4), False, [], None, None, th))


def rbf_theta(pol, rng):
    """Centres spread over the state space, targets 3 N(0, 1): actions across [-u_max, u_max]."""
    x = rng.normal(0.0, [1.0, 2, 2, 2], size=(pol.nc, 4))
    return pol.pack(CARTPOLE.augment(x)[:, list(CARTPOLE.policy_idx)],
                    3 * rng.standard_normal((pol.nc, 1)), default_log_lengthscales(CARTPOLE))


@pytest.fixture(scope="module", params=["rbf", "linear"])
def run(request, tmp_path_factory):
    """A run folder with two controlled trials of different policies."""
    rng = np.random.default_rng(11)
    if request.param == "rbf":
        pol, cfg = RBFPolicy.for_problem(CARTPOLE, 12), LearnerConfig(trials=2, n_centres=12)
        thetas = [rbf_theta(pol, rng) for _ in range(2)]
    else:
        pol = LinearPolicy.for_problem(CARTPOLE)
        cfg = LearnerConfig(trials=2, policy="linear")
        thetas = [rng.standard_normal(pol.n_params) for _ in range(2)]
    d = tmp_path_factory.mktemp("runs") / f"cartpole-{request.param}"
    fake_run(d, cfg, thetas)
    return d, request.param


def states(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.vstack([rng.normal(CARTPOLE.m0, 1.0, size=(n // 2, 4)),
                      rng.uniform(-10, 10, size=(n - n // 2, 4))])


def test_export_and_run_folder_give_the_runs_actions(run, tmp_path):
    run_dir, kind = run
    out = export_policy(run_dir, tmp_path / "ship")
    X = states(200)
    tol = 1e-12 * max(CARTPOLE.u_max)
    for trial in (None, 1):
        rp = load_run_policy(run_dir, trial)
        ref = rp(X)
        assert np.ptp(ref) > 5.0  # the policy is far from constant
        for sp in (load_policy(run_dir, trial=trial),
                   load_policy(out if trial is None else
                               export_policy(run_dir, tmp_path / "ship1", trial=1))):
            assert sp.trial == rp.trial == (2 if trial is None else 1)
            u = sp(X)
            assert u.shape == (200, 1) and np.max(np.abs(u - ref)) <= tol
            assert sp(X[5]).shape == (1,) and abs(sp(X[5])[0] - ref[5, 0]) <= tol
    other = load_run_policy(run_dir, 1)(X)
    assert np.max(np.abs(load_policy(out)(X) - other)) > 1e-3  # trial 2 is not trial 1
    sp = load_policy(out)
    assert (sp.system, sp.state_names, sp.action_names, sp.u_max, sp.dt) == (
        "cartpole", CARTPOLE.state_names, CARTPOLE.action_names, CARTPOLE.u_max, CARTPOLE.dt)
    assert sp.kind == kind and sp.n_centres == (12 if kind == "rbf" else None)
    assert sp.run_dir == str(run_dir.resolve()) and sp.version == aepilco_sym.__version__
    assert sp.created is not None and load_policy(run_dir).created is None


def test_export_folder_contents(run, tmp_path):
    run_dir, kind = run
    out = export_policy(run_dir, tmp_path / "ship")
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["policy.json", "policy.npz", "policy.c", "policy.h", "policy_main.c", "README.txt"])
    meta = json.loads((out / "policy.json").read_text())
    assert meta["format_version"] == FORMAT_VERSION == 1
    assert meta["inputs"] == [["x", 0], ["x", 1], ["x", 2], ["sin", 3], ["cos", 3]]
    assert meta["trial"] == 2 and meta["kind"] == kind
    with np.load(out / "policy.npz", allow_pickle=False) as z:
        assert {k: list(z[k].shape) for k in z.files} == meta["shapes"]
    text = (out / "README.txt").read_text()
    assert "cc -O2 -std=c99 policy.c policy_main.c -lm -o policy_main" in text
    assert "./policy_main 0 0 0 0" in text and "load_policy(" in text
    assert '#include "policy.h"' in (out / "policy.c").read_text()


@pytest.mark.skipif(aepilco_sym.native.compiler() is None, reason="no C compiler")
def test_c_test_program_prints_the_python_actions(run, tmp_path):
    import subprocess

    from aepilco_sym import codegen

    run_dir, _ = run
    out = export_policy(run_dir, tmp_path / "ship")
    exe = tmp_path / "policy_main"
    cc = aepilco_sym.native.compiler()
    build = subprocess.run([cc, "-O2", "-std=c99", "-Wall", "-Werror", "policy.c",
                            "policy_main.c", "-lm", "-o", str(exe)], cwd=out,
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    X = states(120, seed=3)
    words = [[repr(float(v)) for v in x] for x in X]  # repr: the same doubles in C
    text = "\n".join(" ".join(w) for w in words) + "\n"
    proc = subprocess.run([str(exe)], input=text, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stderr
    u = np.array([[float(w) for w in ln.split()] for ln in proc.stdout.splitlines()])
    sp, rp = load_policy(out), load_run_policy(run_dir)
    ref = sp(X)
    assert u.shape == ref.shape == (120, 1)
    scale = codegen.policy_rounding_scale(rp.problem, rp.policy, rp.theta, X)
    assert np.max(scale) < 1e3  # well-conditioned: the bound is near 1e-12 relative to u_max
    assert np.all(np.abs(u - ref)[:, 0] <= 1e-12 * scale)
    assert np.ptp(ref) > 5.0
    one = subprocess.run([str(exe), *words[7]], capture_output=True, text=True)
    assert one.returncode == 0 and float(one.stdout) == u[7, 0]
    for bad_args, stdin in ((["1", "2"], None), (["1", "2", "x", "4"], None), ([], "1 2 3\n")):
        proc = subprocess.run([str(exe), *bad_args], input=stdin, capture_output=True,
                              text=True)
        assert proc.returncode == 2 and proc.stderr and not proc.stdout


def test_newer_or_broken_exports_are_refused_by_name(tmp_path, run):
    run_dir, _ = run
    good = export_policy(run_dir, tmp_path / "good")
    meta = json.loads((good / "policy.json").read_text())

    def variant(name, **changes):
        d = tmp_path / name
        d.mkdir()
        (d / "policy.npz").write_bytes((good / "policy.npz").read_bytes())
        (d / "policy.json").write_text(json.dumps(meta | changes))
        return d

    with pytest.raises(PolicyFileError, match="has format_version 2, newer than this "
                       r"aepilco_sym .* reads \(up to 1\)"):
        load_policy(variant("v2", format_version=2))
    with pytest.raises(PolicyFileError, match="format_version must be an integer, got '1'"):
        load_policy(variant("vstr", format_version="1"))
    with pytest.raises(PolicyFileError, match="'dt' is missing"):
        load_policy(_drop(variant("nodt"), "dt"))
    with pytest.raises(PolicyFileError, match="kind must be 'rbf' or 'linear', got 'mlp'"):
        load_policy(variant("mlp", kind="mlp"))
    with pytest.raises(PolicyFileError, match="u_max must be a list of 1 numbers"):
        load_policy(variant("umax", u_max=[1.0, 2.0]))
    shapes = {k: [n + 1 for n in s] for k, s in meta["shapes"].items()}
    with pytest.raises(PolicyFileError, match="policy.json says float"):
        load_policy(variant("shape", shapes=shapes))
    with pytest.raises(PolicyFileError, match=r"\('tan', 3\)"):
        load_policy(variant("tan", inputs=[*meta["inputs"][:4], ["tan", 3]]))
    d = variant("pickled")
    np.savez(d / "policy.npz", **{k: np.array([object()] * 2) for k in meta["shapes"]})
    with pytest.raises(PolicyFileError, match="cannot be read"):
        load_policy(d)
    (d / "policy.npz").unlink()
    with pytest.raises(PolicyFileError, match="policy.npz cannot be read"):
        load_policy(d)
    with pytest.raises(PolicyFileError, match="is an export of trial 2"):
        load_policy(good, trial=1)
    with pytest.raises(PolicyFileError, match="does not exist"):
        load_policy(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(PolicyFileError, match="neither a policy export"):
        load_policy(tmp_path / "empty")
    assert load_policy(variant("same", trial=2), trial=2).trial == 2


def _drop(d, key):
    meta = json.loads((d / "policy.json").read_text())
    del meta[key]
    (d / "policy.json").write_text(json.dumps(meta))
    return d


def test_the_folder_is_written_whole_or_not_at_all(run, tmp_path, monkeypatch):
    run_dir, _ = run
    out = tmp_path / "ship"
    real_fsync, calls = os.fsync, []

    def failing_fsync(fd):
        calls.append(fd)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(export.os, "fsync", failing_fsync)
    with pytest.raises(OSError, match="No space left"):
        export_policy(run_dir, out)
    assert list(tmp_path.iterdir()) == []  # no DIR, no temporary folder
    monkeypatch.setattr(export.os, "fsync", real_fsync)
    export_policy(run_dir, out, trial=1)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(PolicyFileError, match="already holds a policy export; .* --force"):
        export_policy(run_dir, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    calls.clear()
    monkeypatch.setattr(export.os, "fsync", failing_fsync)
    with pytest.raises(OSError):  # a failed --force leaves the earlier export as it was
        export_policy(run_dir, out, force=True)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    monkeypatch.setattr(export.os, "fsync", real_fsync)
    real_rename = os.rename

    def failing_rename(src, dst):  # fails to move the new folder in, after the old moved out
        if ".tmp-" in str(src):
            raise OSError(5, "Input/output error")
        real_rename(src, dst)

    monkeypatch.setattr(export.os, "rename", failing_rename)
    with pytest.raises(OSError, match="Input/output"):
        export_policy(run_dir, out, force=True)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ship"]
    monkeypatch.setattr(export.os, "rename", real_rename)
    export_policy(run_dir, out, force=True)
    assert load_policy(out).trial == 2 and sorted(p.name for p in tmp_path.iterdir()) == ["ship"]
    other = tmp_path / "notes"
    other.mkdir()
    (other / "a.txt").write_text("mine")
    with pytest.raises(PolicyFileError, match="not empty and holds no policy export"):
        export_policy(run_dir, other, force=True)
    assert [p.name for p in other.iterdir()] == ["a.txt"]
    (tmp_path / "empty").mkdir()
    assert load_policy(export_policy(run_dir, tmp_path / "empty")).trial == 2


def run_cli(args):
    try:
        return cli.main(args)
    except SystemExit as exc:
        return exc.code


def test_export_command(run, tmp_path, capsys):
    run_dir, kind = run
    out = tmp_path / "cartpole-policy"
    assert run_cli(["export", str(run_dir), "--to", str(out), "--trial", "1"]) == 0
    assert f"the cartpole policy of trial 1 ({kind}" in capsys.readouterr().out
    assert load_policy(out).trial == 1
    cases = [([str(tmp_path / "nowhere"), "--to", str(tmp_path / "a")], "nowhere does not exist"),
             ([str(run_dir), "--to", str(tmp_path / "b"), "--trial", "7"],
              "no policy for trial 7 (trials with a policy: 1, 2)"),
             ([str(run_dir), "--to", str(tmp_path / "c"), "--trial", "0"], "--trial must be >= 1"),
             ([str(run_dir), "--to", str(out)], "already holds a policy export"),
             ([str(run_dir), "--to", str(run_dir)], "holds no policy export"),
             ([str(tmp_path), "--to", str(tmp_path / "d")], "no readable aepilco run")]
    for args, msg in cases:
        assert run_cli(["export", *args]) == 2, args
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cartpole-policy"]


#: tests/data/policy-export-v1*/: policy.json + policy.npz written by export_policy (format 1,
#: aepilco_sym 0.1.0) from two fake cartpole runs (one controlled trial each: an RBF policy
#: with 3 centres, and a linear one); the actions at STATES were those runs' RunPolicy
#: actions, printed with repr when the folders were made. A later version must still load
#: them and give these actions.
STATES = [[0.0, 0.0, 0.0, 0.0], [0.5, -1.0, 2.0, 3.0], [-2.0, 1.0, -3.0, -1.0],
          [1.0, 0.3, 0.0, 3.14]]
EXPECTED = {"policy-export-v1": [6.117529148610483, -0.18570006100116832, 0.1645312932231138,
                                 -1.4335621292361949],
            "policy-export-v1-linear": [0.9534478513131703, 9.93165242103815,
                                        -0.898177812329692, 9.724414125431625]}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_a_committed_format_1_export_still_loads(name):
    sp = aepilco_sym.load_policy(DATA / name)
    assert (sp.system, sp.kind, sp.trial) == ("cartpole", "linear" if "linear" in name
                                              else "rbf", 1)
    assert sp.n_centres == (None if "linear" in name else 3) and sp.u_max == (10.0,)
    u = sp(np.array(STATES))
    assert u.shape == (4, 1)
    np.testing.assert_allclose(u[:, 0], EXPECTED[name], rtol=0, atol=1e-12 * 10.0)
    for x, e in zip(STATES, EXPECTED[name], strict=True):
        assert abs(sp(x)[0] - e) <= 1e-12 * 10.0


def test_the_readmes_shipping_example_runs(run, tmp_path, monkeypatch, capsys):
    """README.md, "Shipping a learned policy": its commands, on a fake cartpole run."""
    import re
    import shlex
    import subprocess

    run_dir, _ = run
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    section = text.split("## Shipping a learned policy", 1)[1].split("\n## ", 1)[0]
    export_cmd, python, build = re.findall(r"```(?:bash|python)\n(.*?)```", section, re.S)
    monkeypatch.chdir(tmp_path)
    argv = shlex.split(export_cmd)
    assert argv[:2] == ["aepilco", "export"]
    argv[2] = str(run_dir)  # the README's run folder is a real learning run
    assert cli.main(argv[1:]) == 0
    shown = {}
    exec(compile(python, "README-python", "exec"), shown)
    assert shown["u"].shape == (1,) and shown["U"].shape == (2, 1)
    assert abs(shown["U"][0, 0] - shown["u"][0]) <= 1e-12 * 10.0
    assert "cartpole" in capsys.readouterr().out
    if aepilco_sym.native.compiler() is not None and shutil.which("cc"):
        proc = subprocess.run(["bash", "-e", "-c", build], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        lines = proc.stdout.split()
        ref = shown["policy"]([[0.0] * 4, [0.1, 0.0, 0.0, 3.1]])[:, 0]
        assert len(lines) == 3 and float(lines[0]) == float(lines[1])
        assert np.allclose([float(w) for w in lines[1:]], ref, rtol=0, atol=1e-11)
