"""Shared helpers: the copied PILCO oracle, small random GPs, finite differences."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

ORACLE_PATH = Path(__file__).parent / "data" / "pilco_oracle.json"


def arr(o) -> np.ndarray:
    """Decode the oracle's {"shape", "data"} arrays (row-major) and scalars."""
    if isinstance(o, dict):
        return np.array(o["data"], float).reshape(o["shape"])
    return np.array(o, float)


@pytest.fixture(scope="session")
def oracle():
    return json.loads(ORACLE_PATH.read_text())


def random_gp(rng, N=25, D=3, E=2, ell=1.0, sf=1.0, sn=0.1):
    """A GP (X, Y, hyp, beta, iK stacked (N, N*E)) on random data, via gp_from_hyp."""
    from aepilco_sym.gp import gp_from_hyp

    X = rng.standard_normal((N, D))
    Y = np.column_stack([np.sin(X @ rng.standard_normal(D)) for _ in range(E)])
    Y += 0.05 * rng.standard_normal(Y.shape)
    hyp = np.vstack([np.log(ell) + 0.2 * rng.standard_normal((D, E)),
                     np.full((1, E), np.log(sf)), np.full((1, E), np.log(sn))])
    return gp_from_hyp(X, Y, hyp)


def random_cov(rng, D, scale=0.3):
    A = rng.standard_normal((D, D)) * scale
    return A @ A.T + 0.01 * np.eye(D)


def central_fd(f, x, h=1e-6):
    """Central finite differences of a scalar f at x (any shape), same shape as x."""
    x = np.asarray(x, float)
    g = np.zeros_like(x)
    for i in np.ndindex(x.shape):
        e = np.zeros_like(x)
        e[i] = h
        g[i] = (f(x + e) - f(x - e)) / (2 * h)
    return g


def rel_err(a, b) -> float:
    """||a - b|| / max(||b||, tiny): a metric that fails when a derivative is wrong."""
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))
