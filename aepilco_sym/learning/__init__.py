"""Learning: the settings (``LearnerConfig``, ``SuccessRule``), the records a run yields
(``TrialRecord``), the policy optimiser (``optimize_policy``) and the loop itself (``learn``,
paper Algorithm 1)."""

from .config import METHODS, LearnerConfig
from .loop import data_from_rollouts, learn
from .optimizer import OptimResult, optimize_policy
from .records import SuccessRule, TrialRecord, handover_trial, trials_to_success

__all__ = ["METHODS", "LearnerConfig", "OptimResult", "SuccessRule", "TrialRecord",
           "data_from_rollouts", "handover_trial", "learn", "optimize_policy",
           "trials_to_success"]
