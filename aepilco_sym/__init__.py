"""aepilco-sym: PILCO and AEPILCO with symbolic (CasADi) moment matching and exact derivatives.

Layers, each importing only those before it (README, "Layout"):
util, native -> problems -> blocks -> gp, policy, plant -> objective -> codegen -> learning ->
envs -> runs -> cli. This module re-exports the names most users need; it does not import
envs (the Gymnasium environments, which need the optional gymnasium).
"""

from ._version import __version__
from .gp import GaussianProcess, GPTrainSettings, fit_gp
from .learning import LearnerConfig, TrialRecord, learn
from .objective import Objective, make_objective
from .problems import PROBLEMS, Problem, load_problem
from .runs import load_policy

__all__ = ["PROBLEMS", "GPTrainSettings", "GaussianProcess", "LearnerConfig", "Objective",
           "Problem", "TrialRecord", "__version__", "fit_gp", "learn", "load_policy",
           "load_problem", "make_objective"]
