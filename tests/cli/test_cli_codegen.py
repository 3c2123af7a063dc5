"""aepilco codegen objective: the files, their layout, bad input."""

from __future__ import annotations

import json

from aepilco_sym.objective import INPUT_NAMES

from test_cli import run_cli


def test_codegen_objective_command(tmp_path, capsys):
    out = tmp_path / "cg"
    rc = run_cli(["codegen", "objective", "cartpole", "--N", "20", "--n-centres", "4",
                  "--horizon", "3", "--backend", "graph", "--out", str(out)])
    assert rc == 0
    name = "aepilco_obj_cartpole_N20_H3_nc4_graph"
    for ext in (".c", ".h", ".json"):
        assert (out / f"{name}{ext}").exists()
    lay = json.loads((out / f"{name}.json").read_text())
    assert [i["name"] for i in lay["inputs"]] == list(INPUT_NAMES)
    assert lay["inputs"][5]["shape"] == [20, 80]  # iK (N, N*E)
    assert lay["outputs"][1]["shape"] == [4 * 5 + 4 + 5, 1]
    assert f"int {name}(" in (out / f"{name}.c").read_text()
    assert lay["noisy_input"] is False
    assert run_cli(["codegen", "objective", "cartpole", "--N", "20", "--n-centres", "4",
                    "--horizon", "3", "--backend", "graph", "--noisy-input",
                    "--out", str(out)]) == 0
    assert json.loads((out / f"{name}_noisy.json").read_text())["noisy_input"] is True
    assert run_cli(["codegen", "objective", "cartpol", "--N", "20"]) == 2
    assert run_cli(["codegen", "objective", "cartpole", "--N", "0"]) == 2
    assert "error" in capsys.readouterr().err
