"""Gaussian-process dynamics models in numpy/scipy: training (full GP and FITC), prediction,
and the model object the objective reads.

- ``GaussianProcess``, ``fit_gp``, ``gp_from_hyp``, ``fitc_from_hyp`` (model.py): the user-facing
  model; ``GPTrainSettings`` (settings.py): curbs, noise floor, iteration limits.
- ``full``: full-GP marginal likelihood, training and weights; ``fitc``: the same for FITC with
  inducing inputs; ``predict``: the latent posterior; ``curbs``: penalties, bounds, the start;
  ``se``: the SE kernel and the input checks.
"""

from .fitc import fitc_neg_log_marglik, precompute_fitc, train_fitc
from .full import neg_log_marglik, precompute_full, train_full
from .model import GaussianProcess, fit_gp, fitc_from_hyp, gp_from_hyp
from .predict import predict
from .settings import GPTrainSettings

__all__ = ["GPTrainSettings", "GaussianProcess", "fit_gp", "fitc_from_hyp",
           "fitc_neg_log_marglik", "gp_from_hyp", "neg_log_marglik", "precompute_fitc",
           "precompute_full", "predict", "train_fitc", "train_full"]
