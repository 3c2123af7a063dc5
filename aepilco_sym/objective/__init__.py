"""The AEPILCO objective J(theta) = sum_t E[c(x_t)] -/+ alpha sum_t ln|Sigma_t| (paper Eq. 12).

- ``propagate``: one moment-matching step p(x_t) -> p(x_{t+1}) (augment, policy, GP);
- ``terms``: the per-step stage (E[c], Var[c], ln|Sigma_t|) and the exploration term;
- ``graph``: J over the horizon and its gradient as CasADi Functions, data as inputs;
- ``numeric``: ``Objective`` / ``make_objective``, the ready-to-optimise numeric wrapper;
- ``exploration``: d ln|Sigma_t| / d theta by the paper's closed form (Eqs 13-16).
"""

from .exploration import exploration_gradient_closed_form, sigma_jacobian_function
from .graph import HORIZON_MODES, INPUT_NAMES, ObjectiveFunctions, build_objective
from .numeric import RUNTIME_BACKENDS, Objective, make_objective, resolve_backend

__all__ = ["HORIZON_MODES", "INPUT_NAMES", "RUNTIME_BACKENDS", "Objective", "ObjectiveFunctions",
           "build_objective", "exploration_gradient_closed_form", "make_objective",
           "resolve_backend", "sigma_jacobian_function"]
