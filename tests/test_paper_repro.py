"""The reproduction pipeline in --quick mode: configs, the runner on a Dask LocalCluster and
on local processes (skipping finished runs), and the report step reading only results."""

from __future__ import annotations

import csv
import json
import re

import pytest

from aepilco_sym.runs import folder
from paper_repro import report, run
from paper_repro.configs import FIG3_ALPHAS, METHODS, SYSTEMS, make_config, parse_method


def test_configs_follow_the_paper():
    c = make_config("pendubot", "aepilco-fixed", 3)
    assert (c.n_centres, c.max_iter, c.alpha, c.alpha_decay, c.seed) == (150, 30, 0.005, None, 3)
    d = make_config("cart_double_pendulum", "aepilco-decay-literal", 0)
    assert (d.alpha, d.alpha_decay, d.literal_sign, d.trials) == (0.1, 1000.0, True, 40)
    assert make_config("cartpole", "pilco", 0, variant="reference").max_iter == 150
    assert make_config("cartpole", "pilco", 0, variant="reference").budget_ramp is None
    ramp = make_config("double_pendulum", "pilco", 0, variant="reference-ramp")
    assert [ramp.search_budget(k) for k in (1, 8)] == [19, 150]
    assert make_config("cartpole", "pilco", 0).method == "pilco"
    # the reference package's search with the paper's and the reference's budgets, by name
    assert make_config("cartpole", "pilco", 0).optimizer == "bfgs-wp"
    with pytest.raises(ValueError, match="unknown method"):
        make_config("cartpole", "ppo", 0)
    assert set(SYSTEMS) == {"cartpole", "pendubot", "double_pendulum", "cart_double_pendulum"}
    assert make_config("pendubot", "pilco", 0).stop_after_success == 3
    assert make_config("cartpole", "pilco", 0).stop_after_success is None


def test_the_mixture_variant_is_gpramp_with_the_learners_start_mixture():
    """reference-mixture differs from reference-gpramp in the start mixture only, and that
    is the learner's default (share and when), so its grid measures today's defaults."""
    from dataclasses import asdict

    from aepilco_sym.learning import LearnerConfig

    new, old = (asdict(make_config("cartpole", "pilco", 2, variant=v))
                for v in ("reference-mixture", "reference-gpramp"))
    differ = {k for k in new if new[k] != old[k]}
    assert differ == {"start_mixture", "start_mixture_when"}
    assert (new["start_mixture"], new["start_mixture_when"]) == (0.5, "last")
    assert LearnerConfig().mixture_share(constrained=False) == new["start_mixture"]
    assert LearnerConfig().start_mixture_when == new["start_mixture_when"]


def test_the_scale_free_exploration_methods():
    a = make_config("cartpole", "aepilco-info-auto", 1)
    assert (a.method, a.alpha, a.exploration, a.alpha_decay) == ("aepilco", "auto", "info-gain",
                                                                 None)
    assert make_config("double_pendulum", "aepilco-norm-auto", 0).exploration == "normalised"
    f = make_config("pendubot", "aepilco-info@0.02", 0)
    assert (f.alpha, f.exploration) == (0.02, "info-gain")
    assert make_config("cartpole", "pilco", 0).exploration == "paper"
    for bad in ("aepilco-info", "aepilco-norm", "aepilco-info-auto@0.1"):
        with pytest.raises(ValueError):
            parse_method(bad)


def test_figure3_sweep_names():
    e = make_config("double_pendulum", "aepilco-fixed-literal@0.0015", 2)
    assert (e.alpha, e.literal_sign, e.alpha_decay, e.n_centres) == (0.0015, True, None, 100)
    assert parse_method("aepilco-fixed@1e-4") == ("aepilco-fixed", 1e-4)
    for bad in ("aepilco-decay@0.1", "aepilco-fixed@-1", "aepilco-fixed@nan", "pilco@0.1",
                "aepilco-fixed@x"):
        with pytest.raises(ValueError):
            parse_method(bad)
    tasks = run.make_tasks(["cartpole", "pendubot"], ["pilco", "aepilco-fixed"], range(1),
                           fig3=True)
    names = {(t.system, t.method) for t in tasks}
    assert {("cartpole", "aepilco-fixed@0.1"), ("pendubot", "aepilco-fixed@0.006")} <= names
    # the paper's chosen alpha is the aepilco-fixed run itself, not a second copy
    assert ("cartpole", "aepilco-fixed@0.3") not in names
    assert len(tasks) == 2 * 2 + sum(len(FIG3_ALPHAS[s]) - 1 for s in ("cartpole", "pendubot"))
    with pytest.raises(SystemExit) as exc:  # argparse's error exit, before any run starts
        run.main(["--methods", "aepilco-decay@0.1", "--out", "/nonexistent/never-made"])
    assert exc.value.code == 2


def test_quick_grid_on_dask_then_local_skip_and_report(tmp_path):
    distributed = pytest.importorskip("distributed")
    tasks = run.make_tasks(["cartpole"], ["pilco", "aepilco-fixed", "aepilco-fixed@0.05"],
                           range(2), quick=True, out=tmp_path)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = run.run_grid(tasks, client=client, log=lambda *_: None)
    assert len(res) == 6 and all(r["trials_done"] == 2 for r in res)
    assert all(t.done() for t in tasks)
    assert run.run_grid(tasks, workers=1, log=lambda *_: None) == []  # finished: skipped
    results, md = tmp_path / "results", tmp_path / "REPRO.md"
    assert report.main(["--runs", str(tmp_path), "--variant", "quick", "--results",
                        str(results), "--markdown", str(md)]) == 0
    with open(results / "quick" / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    assert {r["method"] for r in rows} == {"pilco", "aepilco-fixed", "aepilco-fixed@0.05"}
    assert {r["alpha"] for r in rows if r["method"] == "aepilco-fixed@0.05"} == {"0.05"}
    summary = json.loads((results / "quick" / "summary.json").read_text())
    assert "cartpole" in summary["tables"]
    text = md.read_text()
    for heading in ("Table 7 analog", "Table 6 analog", "Table 8 analog", "verdict",
                    "How the policy searches ended"):
        assert heading in text
    assert (results / "quick" / "fig3_cartpole.png").exists()
    assert "](results/quick/fig3_cartpole.png)" in text  # relative link from the markdown
    assert set(METHODS) >= {r["method"] for r in rows} - {"aepilco-fixed@0.05"}
    assert "| cartpole | aepilco-fixed@0.05 | 2 |" in text
    # every finished run evaluated its final policy (10 start states in --quick)
    assert all(json.loads((t.out / "eval.json").read_text())["n_starts"] == 10 for t in tasks)
    assert re.search(r"\| cartpole \| pilco \| 2 \| 0% \| [^|]+ \| \d+% \[\d+%, \d+%\] "
                     r"\(2 runs\) \|", text)
    # how the searches ended, with the non-finite probes recorded (none in these runs)
    assert re.search(r"\| cartpole \| pilco \|( \d+% \|){4} \d+ \| 0% \|", text)


def test_search_end_classifies_the_solvers_words():
    assert report.search_end("STOP: TOTAL NO. OF ITERATIONS REACHED LIMIT") == "iteration limit"
    assert report.search_end("CONVERGENCE: RELATIVE REDUCTION OF F <= FACTR*EPSMCH") == \
        "converged"
    assert report.search_end("ABNORMAL_TERMINATION_IN_LNSRCH") == "line search failed"
    assert report.search_end("ABNORMAL: ") == "line search failed"  # scipy >= 1.15's text
    assert report.search_end("Maximum_Iterations_Exceeded") == "iteration limit"  # IPOPT
    assert report.search_end("Solve_Succeeded") == "converged"
    assert report.search_end("random") == "other"
    assert report.search_end("iteration limit") == "iteration limit"  # learning/bfgs.py
    assert report.search_end("stalled") == "converged"
    assert report.search_end("line search failed twice") == "line search failed"
    assert report.search_end("zero or non-finite gradient") == "other"


def test_decaying_alpha_with_the_papers_omegas_is_pilco():
    """The report's claim: from trial 1, 0.1 exp(-omega t) with omega = 500 / 100 / 1000 is
    numerically zero, so the AEPILCO objective and its gradient equal PILCO's bit for bit."""
    import numpy as np

    from aepilco_sym.objective import make_objective
    from aepilco_sym.problems import CARTPOLE

    from reference.synthetic import cartpole_gp_data

    X, Y, hyp = cartpole_gp_data(np.random.default_rng(3), 40)
    pilco = make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=5, H=10)
    theta = pilco.initial_params()
    J0, g0 = pilco.value_and_grad(theta)
    for system in ("pendubot", "double_pendulum", "cart_double_pendulum"):
        a1 = make_config(system, "aepilco-decay", 0).alpha_at(1, None)
        assert 0 <= a1 < 1e-40
        J, g = make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=5, H=10,
                              alpha=a1).value_and_grad(theta)
        assert J == J0 and np.array_equal(g, g0)
    # while a small but representable alpha does change them (the test can fail)
    J, g = make_objective(CARTPOLE, X, Y, log_hyp=hyp, n_centres=5, H=10,
                          alpha=1e-9).value_and_grad(theta)
    assert J != J0 and not np.array_equal(g, g0)


def test_verdict_names_an_underflowed_decaying_alpha():
    def words(alpha_1):
        t = {"paired": {}, "decay_alpha_1": alpha_1, "omega": 1000.0, "methods": {}}
        return " ".join(report.verdict("cart_double_pendulum", t))

    assert "underflows to 0 from trial 1" in words(0.0)
    assert "is 3.72e-45 at trial 1" in words(3.72e-45)
    assert "PILCO here" not in words(0.1)  # a usable alpha gets no such sentence


def test_verdict_direction_follows_method_minus_pilco():
    def words(diff, p):
        t = {"paired": {"aepilco-fixed": {"pairs": 10, "median_method_minus_pilco": diff,
                                          "wilcoxon_p": p}},
             "decay_alpha_1": 0.1, "omega": 0.2, "methods": {}}
        return " ".join(report.verdict("cartpole", t))

    assert "needs more trials than PILCO" in words(12.0, 0.004)
    assert "method - PILCO: +12 trials" in words(12.0, 0.004)
    assert "needs fewer trials than PILCO" in words(-3.0, 0.01)
    assert "no significant difference" in words(-3.0, 0.2)


def _quick_grid_in_a_repo(tmp_path):
    """A new git repository that ignores .npz files, and the quick cart-pole seed-0 task in it."""
    import subprocess

    repo = tmp_path / "repo"
    repo.mkdir()
    for cmd in (["git", "init", "-q"], ["git", "config", "user.email", "t@t"],
                ["git", "config", "user.name", "t"]):
        subprocess.run(cmd, cwd=repo, check=True)
    (repo / ".gitignore").write_text("*.npz\n")
    return repo, run.make_tasks(["cartpole"], ["pilco"], range(1), quick=True,
                                out=repo / "runs")


def test_finished_runs_are_committed_and_the_report_needs_only_those_files(tmp_path):
    """A grid's small files go into git as each run finishes; the report reads them alone."""
    import shutil
    import subprocess

    repo, tasks = _quick_grid_in_a_repo(tmp_path)
    run.run_grid(tasks, workers=1, log=lambda *_: None, commit=True)
    files = subprocess.run(["git", "ls-files"], cwd=repo, text=True,
                           capture_output=True).stdout.split()
    assert sorted(files) == sorted(f"runs/quick/cartpole/pilco/seed0/{f}" for f in run.KEPT)
    # a fresh clone has only those: the report still works
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(repo), str(clone)], check=True)
    assert not list(clone.rglob("*.npz"))
    assert report.main(["--runs", str(clone / "runs"), "--variant", "quick", "--results",
                        str(tmp_path / "res"), "--markdown", str(tmp_path / "r.md")]) == 0
    md = (tmp_path / "r.md").read_text()
    assert "| cartpole | pilco | 1 |" in md
    here = folder.cpu_name(folder.machine())
    assert f"| cartpole | pilco | 1 | - | {here} (1) |" in md  # the processor it ran on
    shutil.rmtree(clone)


def test_checkpoints_commit_each_trial_with_its_npz_so_a_clone_can_resume(tmp_path):
    import subprocess

    from aepilco_sym.runs import load_trials

    repo, tasks = _quick_grid_in_a_repo(tmp_path)
    run.run_grid(tasks, workers=1, log=lambda *_: None, commit=True, checkpoint=True,
                 poll=0.2)
    seed0 = "runs/quick/cartpole/pilco/seed0"
    n = len(load_trials(repo / seed0, arrays=False))
    files = subprocess.run(["git", "ls-files"], cwd=repo, text=True,
                           capture_output=True).stdout.split()
    assert sorted(files) == sorted([f"{seed0}/{f}" for f in run.KEPT]
                                   + [f"{seed0}/trial_{k:03d}.npz" for k in range(n)])
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(repo), str(clone)], check=True)
    recs = load_trials(clone / seed0)  # the arrays a resume or a replay reads
    assert len(recs) == n and all(r.rollouts for r in recs)
    assert all(r.theta is not None for r in recs[1:])  # trial 0: the random rollout


def test_committing_files_already_committed_is_quiet(tmp_path):
    """A checkpoint that finds no new trial (the run's last look before its final commit)
    reports no git failure."""
    import subprocess

    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    for k, v in (("user.email", "t@t"), ("user.name", "t")):
        subprocess.run(["git", "config", k, v], cwd=tmp_path, check=True)
    (tmp_path / "other.txt").write_text("not ours")  # untracked work of someone else
    f = tmp_path / "runs" / "trials.jsonl"
    f.parent.mkdir()
    f.write_text("{}\n")
    said = []
    run._git_commit(f.parent, [f], "first", said.append)
    run._git_commit(f.parent, [f], "again", said.append)
    assert said == []
    log = subprocess.run(["git", "log", "--oneline"], cwd=tmp_path, text=True,
                         capture_output=True).stdout
    assert len(log.splitlines()) == 1


def test_every_committed_grid_folder_accepts_its_variants_config_so_it_resumes():
    """A new learner default must not turn a committed grid run into "a different run"."""
    from pathlib import Path

    from aepilco_sym.problems import load_problem

    root = Path(run.DEFAULT_OUT)
    folders = sorted(p.parent for p in root.glob("*/*/*/seed*/config.json"))
    assert len(folders) > 20  # the committed grids are there
    for out in folders:
        variant, system, method, seed = out.relative_to(root).parts
        config = make_config(system, method, int(seed[4:]), variant=variant)
        folder.check_run(out, load_problem(system), config)  # raises on any difference


def test_seed_list_runs_exactly_those_seeds(monkeypatch, capsys):
    seen = []
    monkeypatch.setattr(run, "run_grid", lambda tasks, **kw: seen.extend(tasks))
    assert run.main(["--systems", "pendubot", "--methods", "pilco", "--seed-list", "8", "6",
                      "8", "--no-commit"]) == 0
    assert sorted(t.seed for t in seen) == [6, 8]
    with pytest.raises(SystemExit):
        run.main(["--seed-list", "-1"])
    assert "--seed-list takes seeds >= 0, got -1" in capsys.readouterr().err


def _row(system, seed, trials_to_success, budget=20, method="pilco", complete=True):
    from paper_repro.report.rows import RunRow
    return RunRow(system=system, method=method, seed=seed, alpha=0.0, alpha_decay=None,
                  literal_sign=False, budget=budget, trials_done=budget, complete=complete,
                  stopped_early=False, trials_to_success=trials_to_success,
                  stayed_solved=True, distance=None, time_total=0.0, time_per_trial=None,
                  tail_cost=(), conv_pred=None, conv_real=None, alpha_per_trial=(),
                  spread=(), sum_logdet=(), sum_pred_cost=(), search_end=(),
                  search_evals=(), search_failed=())


def test_the_budget_comparison_pairs_seeds_and_counts_failures_as_budget_plus_one():
    from paper_repro.report.variants import compare
    ref = [_row("double_pendulum", s, t) for s, t in enumerate([8, 11, None, 6])]
    ref.append(_row("double_pendulum", 9, 5, complete=False))  # unfinished: not compared
    paper = [_row("double_pendulum", s, t) for s, t in enumerate([12, 15, 11, 16, 10])]
    paper.append(_row("double_pendulum", 9, 3, method="aepilco-fixed"))
    lines = compare({"reference": ref, "paper": paper})
    row = next(ln for ln in lines if ln.startswith("| double_pendulum"))
    # seeds 0-3: 150 needed fewer on 3, more on one (its failure counts as 21 > 11)
    assert row.startswith("| double_pendulum | 4 | 3 / 4 | 9.5 / 13.5 | 3 / 1 / 0 |")
    assert compare({"reference": ref}) == []  # nothing to pair with
    ramp = [_row("double_pendulum", s, t) for s, t in enumerate([10, 11, 10])]
    lines = compare({"reference-ramp": ramp, "reference": ref}, ("reference-ramp", "reference"))
    assert "| seeds | solved (ramp / 150) |" in lines[4]
    row = next(ln for ln in lines if ln.startswith("| double_pendulum"))
    # ramp against 150 on seeds 0-2: 10 vs 8, 11 vs 11, 10 vs a failure (21)
    assert row.startswith("| double_pendulum | 3 | 3 / 2 | 10 / 11 | 1 / 1 / 1 |")


def test_the_comparison_shows_the_final_policies_robustness():
    from dataclasses import replace

    from paper_repro.report.variants import compare
    ref = [replace(_row("cartpole", s, 3), final_eval=f) for s, f in enumerate([0.9, 0.75, 0.95])]
    noisy = [replace(_row("cartpole", s, 4), final_eval=f)
             for s, f in enumerate([1.0, 0.97, None])]
    lines = compare({"reference-noisy": noisy, "reference": ref},
                    ("reference-noisy", "reference"))
    assert "final policies, share of 100 start states (noisy / 150)" in lines[4]
    row = next(ln for ln in lines if ln.startswith("| cartpole"))
    # seed 2 has no evaluation in noisy: its median is over the two that have one
    assert row.endswith("| 98% [98, 99] / 90% [82, 92] |")


def test_cpu_seconds_per_trial_name_the_runs_that_recorded_them():
    from paper_repro.report.stats import _median_of
    assert _median_of([1.0, 3.0]) == "2.0"
    assert _median_of([1.0, 2.0, None]) == "1.5 (2 runs)"  # an older run has no record
    assert _median_of([None, None]) == "-"


def test_pair_prefix_takes_the_trials_before_the_switch_and_only_then(tmp_path):
    """The pair starts with FROM's trials up to the first fit on more than n_inducing points,
    in a folder whose settings are TO's; variants that differ in more than fitc_ramp are
    refused."""
    from paper_repro import pair_prefix

    src = tmp_path / "reference-gpramp" / "double_pendulum" / "pilco" / "seed4"
    src.mkdir(parents=True)
    cfg = make_config("double_pendulum", "pilco", 4, variant="reference-gpramp").to_dict()
    (src / "config.json").write_text(json.dumps({"problem": "double_pendulum",
                                                 "config": cfg}))
    n = [30, 300, 330, 360]
    (src / "trials.jsonl").write_text("".join(json.dumps({"trial": k, "n_train": v}) + "\n"
                                              for k, v in enumerate(n)))
    for k in range(len(n)):
        (src / f"trial_{k:03d}.npz").write_bytes(b"x%d" % k)
    print(pair_prefix.pair(tmp_path, "reference-gpramp", "reference-stuck", "double_pendulum",
                           4, {"fitc_ramp"}))
    dst = tmp_path / "reference-stuck" / "double_pendulum" / "pilco" / "seed4"
    assert [json.loads(x)["n_train"] for x in (dst / "trials.jsonl").read_text().splitlines()] \
        == [30, 300]
    assert sorted(p.name for p in dst.glob("*.npz")) == ["trial_000.npz", "trial_001.npz"]
    assert json.loads((dst / "config.json").read_text())["config"]["fitc_ramp"] is False
    with pytest.raises(SystemExit, match="stuck_trials"):
        pair_prefix.pair(tmp_path, "reference-gpramp", "reference-noisy", "double_pendulum", 4,
                         {"fitc_ramp"})


def test_pair_prefix_at_stuck_branches_at_the_first_stuck_trial(tmp_path):
    """--at stuck takes the trials before the first one the stuck rule (3 failed trials that
    each lowered J by under 1 %) acts in, and the explore-once variant differs from
    gpramp only in the exploration on demand; a source config written before later fields
    compares as the learner reads it."""
    from paper_repro import pair_prefix

    src = tmp_path / "reference-gpramp" / "cart_double_pendulum" / "pilco" / "seed1"
    src.mkdir(parents=True)
    cfg = make_config("cart_double_pendulum", "pilco", 1, variant="reference-gpramp").to_dict()
    del cfg["mc_margin"]  # as in a folder written before the field existed (ABSENT: None)
    (src / "config.json").write_text(json.dumps({"problem": "cart_double_pendulum",
                                                 "config": cfg}))
    # trial 1 lowers J by 2 % (not stuck), 2-4 by 0.2 % each: stuck from trial 5 on
    J0 = [None, 99.0, 97.0, 96.8, 96.6, 96.4, 96.2]
    J = [None, 97.0, 96.8, 96.6, 96.4, 96.2, 96.0]
    rows = [{"trial": k, "n_train": 100 * k, "success": False, "J0": a, "J": b}
            for k, (a, b) in enumerate(zip(J0, J, strict=True))]
    (src / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    for k in range(len(rows)):
        (src / f"trial_{k:03d}.npz").write_bytes(b"x%d" % k)
    config = make_config("cart_double_pendulum", "pilco", 1,
                         variant="reference-gpramp-explore-once")
    assert (config.stuck_explore, config.stuck_explore_once, config.fitc_ramp) == (0.1, True,
                                                                                  True)
    assert pair_prefix.branch_trial(rows, "cart_double_pendulum", config, "stuck") == 5
    assert pair_prefix.branch_trial(rows[:5], "cart_double_pendulum", config, "stuck") == 5
    print(pair_prefix.pair(tmp_path, "reference-gpramp", "reference-gpramp-explore-once",
                           "cart_double_pendulum", 1, {"stuck_explore", "stuck_explore_once"},
                           at="stuck"))
    dst = tmp_path / "reference-gpramp-explore-once" / "cart_double_pendulum" / "pilco" / "seed1"
    assert len((dst / "trials.jsonl").read_text().splitlines()) == 5
    assert len(list(dst.glob("*.npz"))) == 5
    with pytest.raises(ValueError, match="--at"):
        pair_prefix.branch_trial(rows, "cart_double_pendulum", config, "never")
