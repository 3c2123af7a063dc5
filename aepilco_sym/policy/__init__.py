"""Policies with exact output moments at a Gaussian input, each squashed to |u| <= u_max.

A policy knows how theta (1-D) is packed (``split``/``n_params``), what it precomputes once per
objective evaluation (``prepare``), the moments of its squashed output (``moments``, symbolic),
its deterministic actions (``evaluate``, numpy) and a start (``initial_params``).
``RBFPolicy`` (paper Eqs 18-19, the default) and ``LinearPolicy``; ``make_policy`` builds one
for a problem. ``PolicyTable`` is a policy with fixed parameters as plain tables, evaluated with
numpy alone (what an exported policy ships).
"""

from .linear import LinearPolicy
from .make import POLICY_KINDS, actions, make_policy
from .rbf import POLICY_NOISE_STD, RBFPolicy, default_log_lengthscales, sample_centres
from .table import PolicyTable, input_map

__all__ = ["POLICY_KINDS", "POLICY_NOISE_STD", "LinearPolicy", "PolicyTable", "RBFPolicy",
           "actions", "default_log_lengthscales", "input_map", "make_policy", "sample_centres"]
