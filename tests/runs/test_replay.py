"""replay_trial rebuilds a saved trial's objective: same J, same policy search."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aepilco_sym.learning import LearnerConfig, optimize_policy
from aepilco_sym.problems import CARTPOLE
from aepilco_sym.runs import RunFolderError, load_trials, replay_trial, run_to_folder


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "run"
    cfg = LearnerConfig(method="aepilco", alpha=0.01, trials=2, max_iter=4, n_centres=5,
                        seed=3, optimizer="lbfgsb")
    return out, run_to_folder(CARTPOLE, cfg, out, plots=False)


def test_replayed_objective_and_search_match_the_run(saved_run):
    out, recs = saved_run
    for k in (1, 2):
        rp = replay_trial(out, k)
        assert rp.record.trial == k and rp.config.alpha == 0.01
        assert rp.objective.alpha == recs[k].alpha == 0.01
        # J at the policy the run kept is the J it recorded
        assert rp.objective.value(recs[k].theta) == pytest.approx(recs[k].J, rel=1e-12)
        res = optimize_policy(rp.objective, rp.start, method=rp.config.optimizer,
                              max_iter=rp.config.max_iter)
        assert res.n_eval == recs[k].opt_evals
        assert res.J == pytest.approx(recs[k].J, rel=1e-12)
        np.testing.assert_allclose(res.theta, recs[k].theta, rtol=1e-10, atol=1e-12)
    assert np.array_equal(replay_trial(out, 2).start, recs[1].theta)  # starts where 1 ended


def test_replay_refuses_what_is_not_there(saved_run, tmp_path):
    out, _ = saved_run
    with pytest.raises(ValueError, match=r"finished controlled trials \[1, 2\].*got 3"):
        replay_trial(out, 3)
    with pytest.raises(ValueError, match="got 0"):
        replay_trial(out, 0)  # the random rollouts had no objective
    with pytest.raises(RunFolderError, match="no readable aepilco run"):
        replay_trial(tmp_path, 1)


def test_roughness_report_on_a_smooth_objective(saved_run, capsys):
    import re

    from paper_repro import roughness

    out, _ = saved_run
    assert roughness.main([str(out), "2", "--directions", "2"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("trial 2: alpha 0.01")
    rows = re.findall(r"(J|cost part)\s*: noise (\S+), slope (\S+), central difference (\S+)",
                      text)
    assert len(rows) == 4
    for _, noise, slope, fd in rows:  # a small, well-conditioned run: exact slopes, no noise
        assert float(noise) < 1e-8
        assert float(slope) == pytest.approx(float(fd), rel=1e-4, abs=1e-8)


def test_failed_probes_are_recorded_and_old_folders_read_as_unknown(saved_run, tmp_path):
    import shutil

    out, _ = saved_run
    assert [r.opt_failed for r in load_trials(out)] == [None, 0, 0]  # 0: none failed
    evals = [r.gp_evals for r in load_trials(out, arrays=False)]
    assert evals[0] is None and all(isinstance(n, int) and n > 0 for n in evals[1:])
    assert all(r.t_cpu > 0 for r in load_trials(out, arrays=False))  # saved and read back
    old = tmp_path / "old"
    shutil.copytree(out, old)
    lines = (old / "trials.jsonl").read_text().splitlines()
    new = ("opt_failed", "gp_evals", "t_cpu")
    stripped = [json.dumps({k: v for k, v in json.loads(ln).items() if k not in new})
                for ln in lines]
    (old / "trials.jsonl").write_text("\n".join(stripped) + "\n")
    assert [r.opt_failed for r in load_trials(old)] == [None, None, None]
    assert [r.gp_evals for r in load_trials(old)] == [None, None, None]
    assert [r.t_cpu for r in load_trials(old)] == [None, None, None]


def test_a_bfgs_wp_search_with_a_stall_rule_replays_exactly(tmp_path):
    cfg = LearnerConfig(trials=1, max_iter=30, n_centres=5, seed=4, optimizer="bfgs-wp",
                        stall_window=3, stall_tol=1e-2)
    rec = run_to_folder(CARTPOLE, cfg, tmp_path / "run", plots=False)[1]
    res = replay_trial(tmp_path / "run", 1).search()
    assert (res.n_eval, res.J, res.status) == (rec.opt_evals, rec.J, rec.opt_status)
    other = replay_trial(tmp_path / "run", 1).search(method="lbfgsb", stall=None)
    assert other.n_eval != rec.opt_evals  # another search: the check can fail


def test_a_trial_of_a_run_with_a_budget_ramp_replays_with_its_own_budget(tmp_path):
    cfg = LearnerConfig(trials=2, max_iter=12, budget_ramp=3, n_centres=5, seed=2)
    recs = run_to_folder(CARTPOLE, cfg, tmp_path / "run", plots=False)
    for k in (1, 2):  # 4 and 8 line searches, not 12
        res = replay_trial(tmp_path / "run", k).search()
        assert (res.n_iter, res.n_eval, res.J) == (recs[k].opt_iters, recs[k].opt_evals,
                                                   recs[k].J)
        assert res.n_iter <= cfg.search_budget(k) < cfg.max_iter
