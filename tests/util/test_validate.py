"""One style of input check: messages name the value, the wanted shape and what was given,
with plain integers (no numpy reprs)."""

from __future__ import annotations

import numpy as np
import pytest

from aepilco_sym import fit_gp
from aepilco_sym.util.validate import as_array, as_covariance, finite_scalar, integer


def test_messages_have_plain_indices_and_shapes():
    X = np.ones((3, 2))
    X[1, 1] = np.nan
    with pytest.raises(ValueError) as err:
        as_array(X, "X", ("n", 2))
    assert str(err.value) == "X contains a non-finite value at index (1, 1): nan"
    with pytest.raises(ValueError, match=r"^X must have shape \(n, 6\), got \(5,\)$"):
        as_array(np.zeros(5), "X", ("n", 6))
    with pytest.raises(ValueError, match=r"^m must have shape \(3,\), got \(2,\)$"):
        as_array([1.0, 2.0], "m", (3,))
    with pytest.raises(ValueError, match="needs at least 1 row"):
        as_array(np.zeros((0, 2)), "X", ("n", 2))
    with pytest.raises(ValueError, match="must be a numeric array"):
        as_array("abc", "X", ("n",))


def test_a_one_dimensional_training_set_is_told_the_shape_meant():
    """fit_gp used to say 'X must have shape (n, n)' for a 1-D X."""
    with pytest.raises(ValueError, match=r"X must have shape \(n, D\), got \(10,\)"):
        fit_gp(np.zeros(10), np.zeros((10, 1)))


def test_scalars_and_integers():
    assert finite_scalar(np.float64(2.5), "a") == 2.5
    for bad, match in ((float("inf"), "a must be finite"), ("x", "a must be a number"),
                       (True, "a must be a number")):
        with pytest.raises(ValueError, match=match):
            finite_scalar(bad, "a")
    assert integer(np.int64(3), "k") == 3
    for bad in (0, 1.0, True, "2"):
        with pytest.raises(ValueError, match="k must be an integer"):
            integer(bad, "k")
    assert integer(0, "seed", 0) == 0


def test_covariance_checks():
    assert np.array_equal(as_covariance(np.eye(2), "S", 2), np.eye(2))
    with pytest.raises(ValueError, match="not symmetric"):
        as_covariance(np.array([[1.0, 0.5], [0.0, 1.0]]), "S", 2)
    with pytest.raises(ValueError, match="positive semi-definite"):
        as_covariance(-np.eye(2), "S", 2)
