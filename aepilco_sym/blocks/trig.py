"""Exact moments of the sin/cos augmentation of a Gaussian (PILCO's gTrig).

For angles a_k = x[idx[k]] with x ~ N(m, S): E[sin a] = exp(-v/2) sin m, E[cos a] =
exp(-v/2) cos m, and second moments from the product-to-sum identities, using
E[cos(a_k +- a_l)] = exp(-(v_k + v_l +- 2 v_kl)/2) cos(m_k +- m_l) (and likewise sin).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import casadi as ca


def _ecos(mu, var):
    return ca.exp(-var / 2) * ca.cos(mu)


def _esin(mu, var):
    return ca.exp(-var / 2) * ca.sin(mu)


def trig_moments(m, S, idx: Sequence[int], scale: Sequence[float] | None = None):
    """Symbolic moments of y = [e_1 sin a_1, e_1 cos a_1, e_2 sin a_2, ...] (interleaved).

    m (D,), S (D, D) -> M (2I,), S_y (2I, 2I), C (D, 2I) with C = S^-1 Cov[x, y]
    (non-zero only in rows idx).
    """
    I = len(idx)
    e = [1.0] * I if scale is None else list(scale)
    D = m.shape[0]
    mu = [m[i] for i in idx]
    v = [[S[i, j] for j in idx] for i in idx]
    es = [e[k] * _esin(mu[k], v[k][k]) for k in range(I)]
    ec = [e[k] * _ecos(mu[k], v[k][k]) for k in range(I)]
    M = ca.vertcat(*[x for k in range(I) for x in (es[k], ec[k])])
    Sy = type(m).zeros(2 * I, 2 * I)
    for k in range(I):
        for l in range(k, I):
            vp = v[k][k] + v[l][l] + 2 * v[k][l]  # Var[a_k + a_l]
            vm = v[k][k] + v[l][l] - 2 * v[k][l]  # Var[a_k - a_l]
            cp, cm = _ecos(mu[k] + mu[l], vp), _ecos(mu[k] - mu[l], vm)
            sp, sm = _esin(mu[k] + mu[l], vp), _esin(mu[k] - mu[l], vm)
            ee = e[k] * e[l]
            ss = ee * (cm - cp) / 2 - es[k] * es[l]
            cc = ee * (cm + cp) / 2 - ec[k] * ec[l]
            sc = ee * (sp + sm) / 2 - es[k] * ec[l]  # sin a_k cos a_l
            cs = ee * (sp - sm) / 2 - ec[k] * es[l]  # cos a_k sin a_l
            blk = [[ss, sc], [cs, cc]]
            for p in range(2):
                for q in range(2):
                    Sy[2 * k + p, 2 * l + q] = blk[p][q]
                    Sy[2 * l + q, 2 * k + p] = blk[p][q]
    C = type(m).zeros(D, 2 * I)
    for k, i in enumerate(idx):
        C[i, 2 * k] = ec[k]  # d E[sin a]/dm = E[cos a]
        C[i, 2 * k + 1] = -es[k]
    return M, Sy, C


@cache
def trig_function(D: int, idx: tuple[int, ...], scale: tuple[float, ...] | None = None):
    """Function ``trig(m (D,), S (D,D)) -> (M (2I,), S_y (2I,2I), C (D,2I))``, SX."""
    m, S = ca.SX.sym("m", D), ca.SX.sym("S", D, D)
    M, Sy, C = trig_moments(m, S, idx, scale)
    return ca.Function("trig", [m, S], [M, Sy, C], ["m", "S"], ["M", "S_y", "C"])
