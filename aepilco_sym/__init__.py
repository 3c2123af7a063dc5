"""aepilco-sym: PILCO and AEPILCO with symbolic (CasADi) moment matching and exact derivatives."""

from .api import Objective, make_objective
from .gp import GaussianProcess, fit_gp

__all__ = ["GaussianProcess", "Objective", "fit_gp", "make_objective"]
__version__ = "0.1.0"
