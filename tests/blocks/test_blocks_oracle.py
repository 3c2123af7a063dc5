"""Every symbolic block against the original PILCO package's numbers (tests/data)."""

from __future__ import annotations

import numpy as np
import pytest

from aepilco_sym.blocks.cost import saturating_cost_function
from aepilco_sym.blocks.gp_moments import gp_moments_function
from aepilco_sym.blocks.squash import squash_function
from aepilco_sym.blocks.trig import trig_function
from aepilco_sym.gp import gp_from_hyp

from conftest import arr

TOL = 1e-10


def _close(a, b, tol=TOL):
    a = np.array(a, float)
    b = np.array(b, float).reshape(a.shape)
    assert np.max(np.abs(a - b)) <= tol * max(1.0, np.max(np.abs(b))), (a, b)


@pytest.mark.parametrize("k", range(2))
def test_trig_oracle(oracle, k):
    c = oracle["gTrig"]["cases"][k]
    m, v = arr(c["m"]).ravel(), arr(c["v"])
    idx = tuple(int(i) - 1 for i in arr(c["i"]).ravel())
    M, S, C = trig_function(len(m), idx, tuple(arr(c["e"]).ravel()))(m, v)
    _close(M, arr(c["M"]).ravel())
    _close(S, arr(c["V"]))
    _close(C, arr(c["C"]))


@pytest.mark.parametrize("k", range(3))
def test_squash_oracle(oracle, k):
    c = oracle["gSat"]["cases"][k]
    m, v = np.atleast_1d(arr(c["m"])).ravel(), np.atleast_2d(arr(c["v"]))
    idx = [int(i) - 1 for i in np.atleast_1d(arr(c["i"])).ravel()]
    e = tuple(np.atleast_1d(arr(c["e"])).ravel())
    # squash acts on its inputs; the oracle's C is w.r.t. the whole x: chain Cov[x, v] = S[:, idx]
    M, S, C = squash_function(e)(m[idx], v[np.ix_(idx, idx)])
    C_full = np.linalg.lstsq(v, v[:, idx] @ np.array(C), rcond=None)[0] if len(idx) < len(m) \
        else np.array(C)
    _close(M, np.atleast_1d(arr(c["M"])).ravel())
    _close(S, np.atleast_2d(arr(c["S"])))
    _close(C_full, np.atleast_2d(arr(c["C"])), 1e-8)


def _gp(c):
    return gp_from_hyp(arr(c["inputs"]), arr(c["targets"]), arr(c["hyp"]))


@pytest.mark.parametrize("k", range(4))
def test_gp0_oracle(oracle, k):
    """Latent GP at an uncertain input (and, last case, a deterministic one)."""
    c = oracle["gp0"]["cases"][k]
    gp = _gp(c)
    f = gp_moments_function(gp.N, gp.D, gp.E, True)
    M, S, C = f(arr(c["m"]).ravel(), arr(c["s"]), gp.X, gp.beta, gp.hyp, gp.iK_stacked())
    _close(M, arr(c["M"]).ravel(), 1e-9)
    _close(S, arr(c["S"]), 1e-9)
    _close(C, arr(c["V"]), 1e-9)


@pytest.mark.parametrize("k", range(2))
def test_gp2_oracle(oracle, k):
    """The policy's deterministic GP (mean function only, 1e-6 jitter)."""
    c = oracle["gp2"]["cases"][k]
    gp = _gp(c)
    f = gp_moments_function(gp.N, gp.D, gp.E, False)
    M, S, C = f(arr(c["m"]).ravel(), arr(c["s"]), gp.X, gp.beta, gp.hyp)
    _close(M, np.atleast_1d(arr(c["M"])).ravel(), 1e-9)
    _close(S, np.atleast_2d(arr(c["S"])), 1e-9)
    _close(C, arr(c["V"]), 1e-9)


@pytest.mark.parametrize("k", range(2))
def test_saturating_cost_oracle(oracle, k):
    c = oracle["lossSat"]["cases"][k]
    Q = arr(c["Q"])
    lam, V = np.linalg.eigh(Q)
    keep = lam > 1e-12 * lam.max()
    Cc = (V[:, keep] * np.sqrt(lam[keep])).T  # Q = Cc^T Cc
    m = arr(c["m"]).ravel()
    f = saturating_cost_function(len(m), Cc.shape[0], (c["width"],))
    L, S, C = f(m, arr(c["s"]), Cc, arr(c["z"]).ravel())
    _close(L, c["L"])
    _close(S, c["S"])
    _close(C, arr(c["C"]).ravel())
