"""A policy from logged transitions without a simulator (runs/offline.py): the data files,
the model folder (the GP it reloads is the one trained), the policy optimised on it and
exported, and the commands with bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aepilco_sym import cli
from aepilco_sym.gp import GPTrainSettings, fit_gp
from aepilco_sym.learning import LearnerConfig
from aepilco_sym.objective import make_objective
from aepilco_sym.plant import random_policy, simulate
from aepilco_sym.policy import RBFPolicy, actions
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.runs import load_policy
from aepilco_sym.runs.offline import fit_model, load_model, optimise_on_model, read_transitions

HEADER = "x,xd,thd,th,u,x_next,xd_next,thd_next,th_next"
SHORT = LearnerConfig(gp_max_iter=40)  # a short GP training: these tests check plumbing


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """One random-action rollout of the cart pole (40 transitions) as .npz and .csv."""
    p, rng = CARTPOLE, np.random.default_rng(1)
    r = simulate(p, rng.multivariate_normal(p.m0, p.S0), random_policy(p, rng), p.horizon, rng)
    x, u, xn = r.x_obs[:-1], r.u, r.x_obs[1:]
    d = tmp_path_factory.mktemp("logs")
    np.savez(d / "log.npz", x=x, u=u, x_next=xn)
    # columns in another order than the system's: the header decides
    cols = {"x": x[:, 0], "xd": x[:, 1], "thd": x[:, 2], "th": x[:, 3], "u": u[:, 0],
            **{f"{s}_next": xn[:, i] for i, s in enumerate(p.state_names)}}
    order = ["u", *reversed(HEADER.split(",")[5:]), "x", "xd", "thd", "th"]
    np.savetxt(d / "log.csv", np.column_stack([cols[c] for c in order]), delimiter=",",
               header=",".join(order), comments="", fmt="%.17g")
    return d, x, u, xn


def test_transitions_from_npz_and_csv_and_bad_files(logs, tmp_path):
    d, x, u, xn = logs
    for f in ("log.npz", "log.csv"):
        got = read_transitions(d / f, CARTPOLE)
        for a, b in zip(got, (x, u, xn), strict=True):
            assert np.array_equal(a, b)
    rows = np.column_stack([x, u, xn])

    def csv(name, header, data=rows):
        path = tmp_path / name
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")
        return path

    bad = [(csv("a.csv", HEADER.replace("th_next", "phi_next")),
            r"missing \['th_next'\], not known \['phi_next'\]"),
           (csv("b.csv", HEADER + ",extra", np.column_stack([rows, rows[:, :1]])),
            r"not known \['extra'\]"),
           (csv("c.csv", HEADER, np.where(np.arange(9) == 2, np.nan, rows)), "non-finite"),
           (tmp_path / "none.csv", "does not exist"),
           (tmp_path / "log.txt", "must be an .npz or a .csv")]
    (tmp_path / "d.csv").write_text(HEADER + "\n" + ",".join(["1"] * 8 + ["abc"]) + "\n")
    bad.append((tmp_path / "d.csv", "abc"))
    np.savez(tmp_path / "e.npz", x=x, u=u)
    bad.append((tmp_path / "e.npz", "has no array x_next"))
    np.savez(tmp_path / "f.npz", x=x, u=u[:-1], x_next=xn)
    bad.append((tmp_path / "f.npz", r"u must have shape \(40, 1\), got \(39, 1\)"))
    for path, msg in bad:
        with pytest.raises(ValueError, match=msg):
            read_transitions(path, CARTPOLE)


def test_model_folder_and_a_policy_optimised_on_it(logs, tmp_path):
    d, x, u, xn = logs
    p = CARTPOLE
    gp = fit_model(p, d / "log.npz", tmp_path / "model", settings=SHORT)
    # the same GP as fit_gp on the learner's layout, and the same from the csv
    ref = fit_gp(p.gp_inputs(x, u), xn - x, seed=0, n_inducing=p.n_inducing,
                 settings=GPTrainSettings(max_iter=40))
    assert np.array_equal(gp.hyp, ref.hyp) and not gp.sparse
    assert np.array_equal(fit_model(p, d / "log.csv", tmp_path / "m2", settings=SHORT).hyp,
                          gp.hyp)
    meta = json.loads((tmp_path / "model" / "model.json").read_text())
    assert meta["n"] == 40 and meta["problem_source"] == "cartpole"
    p2, gp2 = load_model(tmp_path / "model")
    assert p2 == p and np.array_equal(gp2.hyp, gp.hyp)
    assert np.allclose(gp2.beta, gp.beta, rtol=1e-12, atol=0)

    s = optimise_on_model(tmp_path / "model", tmp_path / "ship", n_centres=5, max_iter=3)
    assert s["J"] < s["J0"] and len(s["pred_cost"]) == p.horizon and s["noisy_input"]
    theta = np.array(s["theta"])
    pol = RBFPolicy.for_problem(p, 5)
    # J of the exported policy on the GP trained in memory (not the reloaded one)
    obj = make_objective(p, None, None, gp=gp, policy=pol, noisy_input=True)
    assert obj.value(theta) == pytest.approx(s["J"], rel=1e-10)
    assert np.allclose(obj.breakdown(theta)["Ec"], s["pred_cost"], rtol=1e-10, atol=0)
    sp = load_policy(tmp_path / "ship")
    X = np.random.default_rng(2).normal(0, 1.0, size=(50, 4))
    assert np.max(np.abs(sp(X) - actions(p, pol, theta, X))) <= 1e-12 * 10.0
    assert sp.run_dir == str((tmp_path / "model").resolve()) and sp.trial is None
    png = (tmp_path / "ship" / "predicted_cost.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def run_cli(args):
    try:
        return cli.main(args)
    except SystemExit as exc:
        return exc.code


def test_fit_gp_and_optimise_commands(logs, tmp_path, capsys):
    d = logs[0]
    model, ship = tmp_path / "model", tmp_path / "ship"
    assert run_cli(["fit-gp", "cartpole", str(d / "log.csv"), "--out", str(model)]) == 0
    assert "GP on 40 points, 6 inputs, 4 outputs" in capsys.readouterr().out
    assert run_cli(["optimise", str(model), "--to", str(ship), "--policy", "linear",
                    "--max-iter", "2", "--no-plots", "--no-noisy-input"]) == 0
    assert "linear policy, predicted J" in capsys.readouterr().out
    assert load_policy(ship).kind == "linear"
    assert not (ship / "predicted_cost.png").exists()
    assert json.loads((ship / "optimise.json").read_text())["noisy_input"] is False
    (tmp_path / "bad.csv").write_text("x,xd\n1,2\n")
    cases = [(["fit-gp", "cartpole", str(tmp_path / "bad.csv"), "--out", str(tmp_path / "a")],
              "missing"),
             (["fit-gp", "cartpol", str(d / "log.csv"), "--out", str(tmp_path / "a")],
              "unknown system 'cartpol'"),
             (["fit-gp", "cartpole", str(d / "log.csv"), "--out", str(model)],
              "already holds a GP model"),
             (["optimise", str(tmp_path / "nowhere"), "--to", str(tmp_path / "b")],
              "no readable GP model"),
             (["optimise", str(model), "--to", str(ship)], "already holds a policy export"),
             (["optimise", str(model), "--to", str(tmp_path / "b"), "--policy", "linear",
               "--n-centres", "5"], "n_centres is a setting of the RBF policy")]
    for args, msg in cases:
        assert run_cli(args) == 2, args
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err, err
    assert sorted(f.name for f in tmp_path.iterdir()) == ["bad.csv", "model", "ship"]
