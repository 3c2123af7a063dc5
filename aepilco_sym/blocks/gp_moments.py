"""Exact moment matching of independent SE-ARD GPs at a Gaussian input (PILCO's gp0 / gp2).

With nu_i = X_i - m, Lambda_a = diag(ell_a^2) and G_a = I + Lambda_a^-1/2 S Lambda_a^-1/2:

    q_ai  = sf_a^2 |G_a|^-1/2 exp(-nu_i^T (S + Lambda_a)^-1 nu_i / 2)
    M_a   = beta_a^T q_a                                        (mean, Eq. 7 averaged over x)
    C_a   = (S + Lambda_a)^-1 nu^T (beta_a * q_a)               (C = S^-1 Cov[x, f_a])
    S_ab  = beta_a^T Q_ab beta_b - M_a M_b  [+ sf_a^2 - tr(iK_a Q_aa) if a = b, latent GP]

where, with p = ell_a^-2 + ell_b^-2, G = I + P^1/2 S P^1/2 (so |R| = |G| for PILCO's
R = S (Lambda_a^-1 + Lambda_b^-1) + I) and T = R^-1 S = P^-1 - P^-1/2 G^-1 P^-1/2:

    ln Q_ab,ij = ln k_a(x_i, m) + ln k_b(x_j, m) - ln|G| / 2 + z_ij^T T z_ij / 2,
    z_ij = Lambda_a^-1 nu_i + Lambda_b^-1 nu_j,

which splits into u_i + v_j + (zeta_a T)_i . zeta_b,j: the form qkernel.py reduces.
Only SPD D x D matrices are factorised, so S may be singular (S = 0 gives the plain prediction).

Two backends compute the same moments. ``"graph"``: the MX graph below, with the N x N work in
qkernel.py; it is the reference the tests compare against. ``"compiled"``: every N-sized part
in one compiled C call with its own adjoint (native/gp_block.py); the D x D factorisations and
the assembly of S_y are then two small SX Functions (``block_prep``, ``_block_assemble``), the
first of them compiled too (``block_prep_compiled``: CasADi's C of it, the same numbers bit for
bit, native/sx_c.py).
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ..native.gp_block import gp_block_compiled
from ..native.sx_c import compiled_sx
from .linalg import spd_inv_logdet
from .qkernel import qkernel_graph

#: How the N-sized work runs: the pure MX graph (reference) or the compiled C block.
BACKENDS = ("graph", "compiled")

#: Jitter the original package adds to the policy's (deterministic GP) output variance.
POLICY_JITTER = 1e-6


def gp_moments_expr(m, S, X, beta, hyp, iK=None, *, backend: str = "graph",
                    epistemic: bool = False):
    """Symbolic moments (MX). m (D,), S (D,D), X (N,D), beta (N,E), hyp (D+2,E), iK (N, N*E).

    iK = [iK_1, ..., iK_E] side by side gives the latent-GP covariance (gp0); iK = None gives the
    covariance of the posterior mean function plus POLICY_JITTER (gp2, the RBF policy).
    ``backend`` is one of BACKENDS (see the module docstring). Returns M (E,), S_y (E,E),
    C (D,E); with ``epistemic`` (latent GP only) also V (E,), the expected posterior variance
    of each latent function, V_a = E_x[var f_a(x)] = sf_a^2 - tr(iK_a Q_aa): the model's own
    uncertainty at the input distribution, the part of S_aa the data could remove.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if epistemic and iK is None:
        raise ValueError("the expected posterior variance needs the latent GP (iK)")
    N, D = X.shape
    E = beta.shape[1]
    if backend == "compiled":
        iB, ldGa, T, ldG = block_prep_compiled(D, E)(S, hyp)
        latent = iK is not None
        block = gp_block_compiled(N, D, E, latent)
        outs = block(X, m, beta, hyp, iB, ldGa, T, ldG, *([iK] if latent else []))
        M, C, s = outs[:3]
        Sy = _block_assemble(E, latent)(M, s, *([outs[3], hyp[D, :].T] if latent else []))
        if epistemic:
            return M, Sy, C, ca.exp(2 * hyp[D, :].T) - outs[3]
        return M, Sy, C
    onesN = ca.DM.ones(N, 1)
    invD = spd_inv_logdet(D)
    nu = X - onesN @ m.T  # (N, D)
    iell2 = [ca.exp(-2 * hyp[:D, a]) for a in range(E)]
    lsf2 = [2 * hyp[D, a] for a in range(E)]
    zeta = [nu @ ca.diag(iell2[a]) for a in range(E)]  # Lambda_a^-1 nu_i, rows
    lk = [lsf2[a] - ca.sum2(nu * zeta[a]) / 2 for a in range(E)]  # ln k_a(x_i, m)

    M, C = [], []
    for a in range(E):
        ih = ca.sqrt(iell2[a])
        Ginv, ldG = invD(ca.DM.eye(D) + ca.diag(ih) @ S @ ca.diag(ih))
        iB = ca.diag(ih) @ Ginv @ ca.diag(ih)  # (S + Lambda_a)^-1
        t = nu @ iB
        q = ca.exp(lsf2[a] - ldG / 2 - ca.sum2(t * nu) / 2)
        lb = q * beta[:, a]
        M.append(ca.sum1(lb))
        C.append(t.T @ lb)
    M = ca.vertcat(*M)
    C = ca.horzcat(*C)

    Sy = [[None] * E for _ in range(E)]
    V = [None] * E
    for a in range(E):
        for b in range(a, E):
            p = iell2[a] + iell2[b]
            ph = ca.sqrt(p)
            Ginv, ldG = invD(ca.DM.eye(D) + ca.diag(ph) @ S @ ca.diag(ph))
            T = ca.diag(1 / p) - ca.diag(1 / ph) @ Ginv @ ca.diag(1 / ph)
            Aa, Ab = zeta[a] @ T, zeta[b] @ T
            ua = lk[a] + ca.sum2(Aa * zeta[a]) / 2 - ldG / 2
            vb = lk[b] + ca.sum2(Ab * zeta[b]) / 2
            args = [Aa, zeta[b], ua, vb, beta[:, a], beta[:, b]]
            if a == b and iK is not None:
                s, tr = qkernel_graph(N, D, True)(*args, iK[:, a * N:(a + 1) * N])
                V[a] = ca.exp(lsf2[a]) - tr
                Sy[a][a] = s - M[a] ** 2 + ca.exp(lsf2[a]) - tr  # this order: same round-off
            else:
                s = qkernel_graph(N, D, False)(*args)
                Sy[a][b] = s - M[a] * M[b]
                if a == b:
                    Sy[a][a] += POLICY_JITTER
            Sy[b][a] = Sy[a][b]
    Sy = ca.vertcat(*[ca.horzcat(*row) for row in Sy])
    if epistemic:
        return M, Sy, C, ca.vertcat(*V)
    return M, Sy, C


def _pairs(E: int):
    """The output pairs (a, b), a <= b, in the order of the block's s and T."""
    return [(a, b) for a in range(E) for b in range(a, E)]


@cache
def block_prep(D: int, E: int) -> ca.Function:
    """SX ``(S, hyp) -> iB (D, D*E), ldGa (E,), T (D, D*P), ldG (P,)`` for the compiled block."""
    S, hyp = ca.SX.sym("S", D, D), ca.SX.sym("hyp", D + 2, E)
    invD = spd_inv_logdet(D)
    iell2 = [ca.exp(-2 * hyp[:D, a]) for a in range(E)]
    iB, ldGa, T, ldG = [], [], [], []
    for a in range(E):
        ih = ca.sqrt(iell2[a])
        Ginv, ld = invD(ca.SX.eye(D) + ca.diag(ih) @ S @ ca.diag(ih))
        iB.append(ca.diag(ih) @ Ginv @ ca.diag(ih))
        ldGa.append(ld)
    for a, b in _pairs(E):
        p = iell2[a] + iell2[b]
        ph = ca.sqrt(p)
        Ginv, ld = invD(ca.SX.eye(D) + ca.diag(ph) @ S @ ca.diag(ph))
        T.append(ca.diag(1 / p) - ca.diag(1 / ph) @ Ginv @ ca.diag(1 / ph))
        ldG.append(ld)
    return ca.Function(prep_name(D, E), [S, hyp], [ca.horzcat(*iB), ca.vertcat(*ldGa),
                       ca.horzcat(*T), ca.vertcat(*ldG)], ["S", "hyp"],
                       ["iB", "ldGa", "T", "ldG"])


def prep_name(D: int, E: int) -> str:
    """Name of ``block_prep(D, E)``, and the symbol of its compiled C: gpprep_D6_E4."""
    return f"gpprep_D{D}_E{E}"


@cache
def block_prep_compiled(D: int, E: int) -> ca.Function:
    """``block_prep(D, E)`` as compiled C (native/sx_c.py): the same Function, bit for bit,
    without the SX virtual machine's overhead on the hot path."""
    return compiled_sx(block_prep(D, E))


@cache
def _block_assemble(E: int, latent: bool) -> ca.Function:
    """SX ``(M, s[, t, log_sf]) -> S_y``: S_ab = s_ab - M_a M_b (+ sf_a^2 - t_a or the jitter)."""
    M, s = ca.SX.sym("M", E), ca.SX.sym("s", len(_pairs(E)))
    ins = [M, s]
    if latent:
        t, lsf = ca.SX.sym("t", E), ca.SX.sym("log_sf", E)
        ins += [t, lsf]
    Sy = [[None] * E for _ in range(E)]
    for k, (a, b) in enumerate(_pairs(E)):
        Sy[a][b] = s[k] - M[a] * M[b]
        if a == b:
            Sy[a][a] += ca.exp(2 * lsf[a]) - t[a] if latent else POLICY_JITTER
        Sy[b][a] = Sy[a][b]
    return ca.Function("gp_block_assemble", ins, [ca.vertcat(*[ca.horzcat(*r) for r in Sy])])


@cache
def gp_moments_function(N: int, D: int, E: int, latent: bool = True,
                        backend: str = "graph") -> ca.Function:
    """Function ``gp_moments(m, S, X, beta, hyp[, iK]) -> (M, S_y, C)``; see gp_moments_expr."""
    m, S = ca.MX.sym("m", D), ca.MX.sym("S", D, D)
    X, beta = ca.MX.sym("X", N, D), ca.MX.sym("beta", N, E)
    hyp = ca.MX.sym("hyp", D + 2, E)
    ins, names = [m, S, X, beta, hyp], ["m", "S", "X", "beta", "hyp"]
    iK = None
    if latent:
        iK = ca.MX.sym("iK", N, N * E)
        ins.append(iK)
        names.append("iK")
    M, Sy, C = gp_moments_expr(m, S, X, beta, hyp, iK, backend=backend)
    name = "gp_moments" if latent else "gp_mean_moments"
    return ca.Function(name, ins, [M, Sy, C], names, ["M", "S_y", "C"])
