"""Robustness of a learned policy: rollouts from many start states, the run's success rule
per rollout, eval.json/eval.png, and the final evaluation of a finished run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aepilco_sym import cli
from aepilco_sym.learning import LearnerConfig, SuccessRule
from aepilco_sym.plant import simulator
from aepilco_sym.policy import LinearPolicy
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.runs import folder, runner
from aepilco_sym.runs.evaluate import evaluate_policy, evaluate_run

FAST = {"max_iter": 3, "n_centres": 5}


def test_each_rollout_is_judged_by_the_rule_and_seeds_repeat():
    pol = LinearPolicy.for_problem(CARTPOLE)
    theta = np.zeros(pol.n_params)  # u = 0: the pole hangs, cost just below 1, start-dependent
    lax = evaluate_policy(CARTPOLE, pol, theta, SuccessRule(1.01, 5), n_starts=6, seed=1)
    strict = evaluate_policy(CARTPOLE, pol, theta, SuccessRule(1e-9, 5), n_starts=6, seed=1)
    assert lax.success_rate == 1.0 and strict.success_rate == 0.0  # cost < 1 always, > 1e-9
    assert np.array_equal(lax.real_cost, strict.real_cost)  # the same rollouts
    tail = np.sort(lax.real_cost[:, -5:].max(1))
    mid = SuccessRule(float((tail[2] + tail[3]) / 2), 5)  # between two rollouts' worst tails
    ev = evaluate_policy(CARTPOLE, pol, theta, mid, n_starts=6, seed=1)
    assert np.array_equal(ev.success, [mid(c) for c in ev.real_cost])
    assert 0 < ev.success_rate < 1
    other = evaluate_policy(CARTPOLE, pol, theta, mid, n_starts=6, seed=2)
    assert not np.array_equal(other.real_cost, ev.real_cost)
    assert ev.real_cost.shape == (6, CARTPOLE.horizon)


def test_a_constrained_evaluation_counts_each_start_state_s_steps_outside():
    pol = LinearPolicy.for_problem(CARTPOLE)
    theta = np.zeros(pol.n_params)  # u = 0: the cart keeps its start velocity, roughly
    rule = SuccessRule(1.01, 5)
    plain = evaluate_policy(CARTPOLE, pol, theta, rule, n_starts=6, seed=3)
    track = CARTPOLE.constraint_set((("x", -0.15, 0.15),))
    ev = evaluate_policy(CARTPOLE, pol, theta, rule, n_starts=6, seed=3, constraints=track)
    assert plain.outside is None and plain.n_outside is None and "n_outside" not in \
        plain.summary()
    assert np.array_equal(ev.real_cost, plain.real_cost)  # counting changes no rollout
    # the same rollouts again, from the documented random stream, counted here
    rng = np.random.default_rng([3, 1_000_003])
    sim = simulator(CARTPOLE)
    xs = [sim(lambda x, t: np.zeros(1), CARTPOLE.horizon, rng).x_true[1:, 0] for _ in range(6)]
    want = [int(np.sum(np.abs(x) > 0.15)) for x in xs]
    assert ev.outside.tolist() == want and 0 < ev.n_outside < 6  # some starts leave, not all
    assert ev.summary()["n_outside"] == ev.n_outside and \
        ev.summary()["steps_outside"] == sum(want)
    wide = CARTPOLE.constraint_set((("x", -100.0, 100.0),))
    assert evaluate_policy(CARTPOLE, pol, theta, rule, n_starts=6, seed=3,
                           constraints=wide).n_outside == 0


def test_a_finished_run_evaluates_its_final_policy(tmp_path, capsys):
    out = tmp_path / "run"
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=1, **FAST), out, eval_starts=4)
    ev = json.loads((out / "eval.json").read_text())
    assert ev["trial"] == 1 and ev["n_starts"] == 4 and (out / "eval.png").exists()
    again = evaluate_run(out, n_starts=4)  # the same numbers from the folder alone
    assert again.success_rate == ev["success_rate"]
    assert np.mean(again.real_cost) == pytest.approx(ev["mean_cost"])
    # extended by a trial: the new final policy is evaluated
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=2, **FAST), out, eval_starts=4)
    assert json.loads((out / "eval.json").read_text())["trial"] == 2
    assert cli.main(["eval", str(out), "--starts", "3", "--trial", "1", "--no-plots"]) == 0
    assert "the policy of trial 1 succeeds from" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        cli.main(["eval", str(tmp_path / "nowhere")])
    assert exc.value.code == 2


def test_a_run_hands_over_its_latest_success_not_a_last_trial_that_failed(tmp_path):
    from aepilco_sym.learning import handover_trial
    from aepilco_sym.runs import load_run_policy

    out = tmp_path / "run"
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=3, **FAST), out, plots=False,
                         eval_starts=0)
    recs = folder.load_trials(out)
    assert not any(r.success for r in recs)  # 3 line searches: nothing solved
    assert load_run_policy(out).trial == 3  # no success: the last trial's policy
    # as in a run that relapsed: trial 2 succeeded, trial 3 failed
    path = out / "trials.jsonl"
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    lines[2]["success"] = True
    path.write_text("".join(json.dumps(r) + "\n" for r in lines))
    assert handover_trial(folder.load_trials(out, arrays=False)) == 2
    rp = load_run_policy(out)
    assert rp.trial == 2 and np.array_equal(rp.theta, recs[2].theta)
    assert not np.array_equal(rp.theta, recs[3].theta)
    assert load_run_policy(out, 3).trial == 3  # a chosen trial is still that trial
    # the finished run's evaluation is of the handed-over policy
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=3, **FAST), out, plots=False,
                         eval_starts=3)
    assert json.loads((out / "eval.json").read_text())["trial"] == 2
    assert evaluate_run(out, n_starts=3, plot=False).trial == 2


def test_an_unfinished_run_is_not_evaluated(tmp_path, monkeypatch):
    real_learn = runner.learn

    def one_trial(problem, config, history=(), progress=None, collect=None):
        gen = real_learn(problem, config, history=history, progress=progress, collect=collect)
        yield next(gen)
        yield next(gen)

    monkeypatch.setattr(runner, "learn", one_trial)
    out = tmp_path / "run"
    runner.run_to_folder(CARTPOLE, LearnerConfig(trials=3, **FAST), out, plots=False,
                         eval_starts=4)
    assert [r.trial for r in folder.load_trials(out)] == [0, 1]
    assert not (out / "eval.json").exists()
