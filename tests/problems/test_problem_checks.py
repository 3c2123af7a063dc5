"""A Problem checks itself: an inconsistent record is refused with the field named; a
user's system loads from a file or module; the drawings agree with the cost geometry."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from aepilco_sym import plant
from aepilco_sym.problems import CARTPOLE, PROBLEMS, Problem, load_problem


@pytest.mark.parametrize("change, match", [
    ({"angle_idx": (4,)}, r"angle_idx \(4,\) has \[4\] out of range for 4 states"),
    ({"angle_idx": (3, 3)}, "repeats an index"),
    ({"angle_idx": (1.5,)}, "angle_idx must be a sequence of integers"),
    ({"cost_C": ((1.0, 0.0, 0.0, 0.0, 0.5),)}, "cost_C has width 5, expected 6"),
    ({"cost_C": (1.0, 0.0)}, r"cost_C must have shape \(K, 6\), got \(2,\)"),
    ({"cost_target": (0.0,) * 5}, r"cost_target must have shape \(6,\)"),
    ({"dt": 0.0}, "dt must be > 0"),
    ({"dt": -0.1}, "dt must be > 0"),
    ({"dt": math.nan}, "dt must be finite"),
    ({"horizon": 0}, "horizon must be an integer >= 1"),
    ({"horizon": 2.5}, "horizon must be an integer"),
    ({"mu0": (0.0, math.inf, 0.0, 0.0)}, r"mu0 contains a non-finite value at index \(1,\)"),
    ({"mu0": (0.0, 0.0)}, r"mu0 must have shape \(4,\)"),
    ({"s0_std": (0.1, -0.1, 0.1, 0.1)}, "every entry of s0_std must be >= 0"),
    ({"u_max": (0.0,)}, "every entry of u_max must be > 0"),
    ({"u_max": (1.0, 2.0)}, r"u_max must have shape \(1,\)"),
    ({"cost_widths": ()}, "cost_widths is empty"),
    ({"constants": (("g", math.nan),)}, "constant 'g' must be finite"),
    ({"n_centres": 0}, "n_centres must be an integer >= 1"),
    ({"ode": 3}, "ode must be a function or None"),
    ({"draw": 3}, "draw must be a function or None"),
    ({"default_alpha": math.nan}, "default_alpha must be finite"),
    ({"state_names": ()}, "state_names must be a non-empty sequence of strings"),
    ({"name": "my system"}, "Problem name must be an identifier"),
])
def test_an_inconsistent_problem_names_the_field(change, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(CARTPOLE, **change)


def test_lists_and_arrays_are_stored_as_tuples():
    p = dataclasses.replace(CARTPOLE, mu0=np.zeros(4), u_max=[10], angle_idx=[3],
                            cost_C=np.asarray(CARTPOLE.cost_C))
    assert p == CARTPOLE and hash(p) == hash(CARTPOLE)
    assert isinstance(p.mu0, tuple) and isinstance(p.cost_C[0], tuple)


def test_an_ode_of_the_wrong_size_or_kind_is_named():
    short = dataclasses.replace(CARTPOLE, name="short", ode=lambda x, u: ca.vertcat(x[0], x[1]))
    with pytest.raises(ValueError, match=r"'short': ode\(x, u\) returned shape \(2, 1\)"):
        plant.integrator(short)
    numpyish = dataclasses.replace(CARTPOLE, name="numpyish",
                                   ode=lambda x, u: np.array([np.sin(x[0])] * 4))
    with pytest.raises(ValueError, match="(?s)'numpyish': ode.*casadi operations"):
        plant.integrator(numpyish)


def test_load_problem_by_name_file_and_module(tmp_path):
    assert load_problem("cartpole") == CARTPOLE and load_problem("cartpole").source == "cartpole"
    f = tmp_path / "mine.py"
    f.write_text("import dataclasses\nfrom aepilco_sym.problems import CARTPOLE\n"
                 "MINE = dataclasses.replace(CARTPOLE, name='mine')\nOTHER = 3\n")
    p = load_problem(f"{f}:MINE")
    assert p.name == "mine" and p.source == f"{f.resolve()}:MINE"
    assert load_problem("aepilco_sym.problems.pendubot:PENDUBOT") == PROBLEMS["pendubot"]
    for spec, match in ((f"{f}:OTHER", "OTHER is not an aepilco_sym Problem"),
                        (f"{f}:NONE", "defines no 'NONE'"),
                        (f"{tmp_path}/absent.py:X", "no file"),
                        ("no_such_module_xyz:X", "cannot import module"),
                        ("cartpol", "unknown system 'cartpol'")):
        with pytest.raises(ValueError, match=match):
            load_problem(spec)
    broken = tmp_path / "broken.py"
    broken.write_text("raise RuntimeError('my bug')\n")
    with pytest.raises(ValueError, match="importing .*broken.py failed: RuntimeError: my bug"):
        load_problem(f"{broken}:X")


@pytest.mark.parametrize("name", list(PROBLEMS))
def test_drawing_tip_matches_cost_geometry(name):
    """The drawing's tip is where the cost says: at the target, c = 0 and the tip is highest."""
    p = PROBLEMS[name]
    target = np.asarray(p.cost_target[: p.n_state])
    assert p.cost(target) < 1e-12
    up, down = p.draw(target), p.draw(p.m0)
    assert up[-1, 1] > 0 > down[-1, 1]


def test_problem_is_exported_for_users():
    import aepilco_sym

    assert aepilco_sym.Problem is Problem and aepilco_sym.load_problem is load_problem
