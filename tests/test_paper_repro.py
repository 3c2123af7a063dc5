"""The reproduction pipeline in --quick mode: configs, the runner on a Dask LocalCluster and
on local processes (skipping finished runs), and the report step reading only results."""

from __future__ import annotations

import csv
import json

import pytest

from paper_repro import report, run
from paper_repro.configs import METHODS, SYSTEMS, make_config


def test_configs_follow_the_paper():
    c = make_config("pendubot", "aepilco-fixed", 3)
    assert (c.n_centres, c.max_iter, c.alpha, c.alpha_decay, c.seed) == (150, 30, 0.005, None, 3)
    d = make_config("cart_double_pendulum", "aepilco-decay-literal", 0)
    assert (d.alpha, d.alpha_decay, d.literal_sign, d.trials) == (0.1, 1000.0, True, 40)
    assert make_config("cartpole", "pilco", 0, variant="reference").max_iter == 150
    assert make_config("cartpole", "pilco", 0).method == "pilco"
    with pytest.raises(ValueError, match="unknown method"):
        make_config("cartpole", "ppo", 0)
    assert set(SYSTEMS) == {"cartpole", "pendubot", "double_pendulum", "cart_double_pendulum"}


def test_quick_grid_on_dask_then_local_skip_and_report(tmp_path):
    distributed = pytest.importorskip("distributed")
    tasks = run.make_tasks(["cartpole"], ["pilco", "aepilco-fixed"], range(2), quick=True,
                           out=tmp_path)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = run.run_grid(tasks, client=client, log=lambda *_: None)
    assert len(res) == 4 and all(r["trials_done"] == 2 for r in res)
    assert all(t.done() for t in tasks)
    assert run.run_grid(tasks, workers=1, log=lambda *_: None) == []  # finished: skipped
    results, md = tmp_path / "results", tmp_path / "REPRO.md"
    assert report.main(["--runs", str(tmp_path), "--variant", "quick", "--results",
                        str(results), "--markdown", str(md)]) == 0
    with open(results / "quick" / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and {r["method"] for r in rows} == {"pilco", "aepilco-fixed"}
    summary = json.loads((results / "quick" / "summary.json").read_text())
    assert "cartpole" in summary["tables"]
    text = md.read_text()
    for heading in ("Table 7 analog", "Table 6 analog", "Table 8 analog", "verdict"):
        assert heading in text
    assert (results / "quick" / "fig3_cartpole.png").exists()
    assert "](results/quick/fig3_cartpole.png)" in text  # relative link from the markdown
    assert set(METHODS) >= {r["method"] for r in rows}
