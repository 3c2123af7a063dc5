"""Symbolic blocks: CasADi Functions from a Gaussian input (m, S) to its output moments
(M, S_y, C), with C = S^-1 Cov[x, y] (PILCO's contract), plus the small SPD algebra they use.

- ``trig``: sin/cos augmentation of angles (gTrig);  ``squash``: u_max (9 sin v + sin 3v) / 8
  (gSat);  ``cost``: the saturating cost (Eq. 3);  ``gp_moments``: SE-ARD GP moment matching
  (gp0 / gp2), on the "graph" or the "compiled" backend;  ``linalg``: SX Cholesky, inverse and
  log-determinant of D x D matrices.
"""

from .cost import saturating_cost_function, saturating_cost_moments
from .gp_moments import BACKENDS, gp_moments_expr, gp_moments_function
from .linalg import PIVOT_FLOOR, spd_inv_logdet, spd_logdet
from .squash import squash_function, squash_moments, squashed
from .trig import trig_function, trig_moments

__all__ = ["BACKENDS", "PIVOT_FLOOR", "gp_moments_expr", "gp_moments_function",
           "saturating_cost_function", "saturating_cost_moments", "spd_inv_logdet", "spd_logdet",
           "squash_function", "squash_moments", "squashed", "trig_function", "trig_moments"]
