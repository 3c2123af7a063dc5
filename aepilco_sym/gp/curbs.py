"""Soft curbs and hard bounds on GP hyperparameters, the default start, and the L-BFGS-B run.

Two curb penalties (a high even power p, ~0 inside, a steep wall outside) are added to each
negative log marginal likelihood:

- length-scale curb: sum_d ((log ell_d - log std_d(X)) / log(ls_ratio))^p, which is ~0 while
  ell_d is within a factor ``ls_ratio`` of the std of input dimension d and blows up beyond;
- signal-to-noise curb: ((log sf - log sn) / log(snr_max))^p, ~0 while sf/sn < snr_max (being an
  even power it equally curbs sn/sf > snr_max, which is harmless).

The noise floor is a hard lower bound log sn >= log(noise_floor) inside the L-BFGS-B box (no
penalty). The box also has wide "safety" limits on the other hyperparameters (``hyp_bounds``),
far outside the region the curbs allow, that only stop line searches from wandering into
overflow.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from ..util.tracker import BestTracker
from .se import log_std
from .settings import GPTrainSettings

# Safety box half-width (in log space) for hyperparameters other than the noise lower bound.
_SAFETY_LOG = math.log(1e4)


def y_scale(y: np.ndarray, noise_floor: float) -> float:
    """Scale of targets y for the bounds and the start: std, or a safe value if ~0."""
    s = float(np.std(y))
    return s if s > noise_floor else max(noise_floor, float(np.max(np.abs(y))), 1.0)


def penalty(hyp_a: np.ndarray, log_std_x: np.ndarray, s: GPTrainSettings):
    """Curb penalties and their gradient wrt hyp_a."""
    D = log_std_x.size
    p = s.penalty_power
    g = np.zeros(D + 2)
    c_ell = math.log(s.ls_ratio)
    u = (hyp_a[:D] - log_std_x) / c_ell
    val = float(np.sum(u**p))
    g[:D] = p * u ** (p - 1) / c_ell
    c_snr = math.log(s.snr_max)
    r = (hyp_a[D] - hyp_a[D + 1]) / c_snr
    val += r**p
    g[D] = p * r ** (p - 1) / c_snr
    g[D + 1] = -g[D]
    return val, g


def hyp_bounds(log_std_x: np.ndarray, y: np.ndarray, s: GPTrainSettings):
    """L-BFGS-B box for one output: log sn >= log(noise_floor) (the noise floor) and wide safety
    limits: log ell_d within log std_d +- 2 log(ls_ratio) (curb penalty there ~2^p), log sf and
    log sn within log(scale(y)) +- log(1e4) (with scale(y) >= noise_floor)."""
    ly = math.log(y_scale(y, s.noise_floor))
    lo_n = math.log(s.noise_floor)
    w = 2.0 * math.log(s.ls_ratio)
    b = [(float(m - w), float(m + w)) for m in log_std_x]
    b.append((ly - _SAFETY_LOG, ly + _SAFETY_LOG))
    b.append((lo_n, max(ly + _SAFETY_LOG, lo_n + 1.0)))
    return b


def clip_to(x: np.ndarray, bounds) -> np.ndarray:
    """x clipped into the box ``bounds`` [(lo, hi), ...] (None = unbounded)."""
    lo = np.array([-np.inf if b[0] is None else b[0] for b in bounds], dtype=float)
    hi = np.array([np.inf if b[1] is None else b[1] for b in bounds], dtype=float)
    return np.clip(x, lo, hi)


def default_hyp(X: np.ndarray, Y: np.ndarray, s: GPTrainSettings) -> np.ndarray:
    """Length-scales = std of X per dimension, sf = std of y, sn = sf / 10."""
    D, E = X.shape[1], Y.shape[1]
    hyp = np.empty((D + 2, E))
    lsx = log_std(X)
    for a in range(E):
        lsf = math.log(y_scale(Y[:, a], s.noise_floor))
        hyp[:D, a] = lsx
        hyp[D, a] = lsf
        hyp[D + 1, a] = max(lsf - math.log(10.0), math.log(s.noise_floor))
    return hyp


class Progress:
    """L-BFGS-B callback: stop once ``window`` iterations lowered the objective by less than
    ``rtol`` * max(|f|, 1), instead of always running to the iteration limit."""

    def __init__(self, window: int, rtol: float):
        self.window, self.rtol = window, rtol
        self.best: list[float] = []

    def __call__(self, intermediate_result):  # scipy passes the OptimizeResult by this name
        f = float(intermediate_result.fun)
        self.best.append(min(f, self.best[-1]) if self.best else f)
        if len(self.best) > self.window:
            before, now = self.best[-self.window - 1], self.best[-1]
            if before - now < self.rtol * max(abs(now), 1.0):
                raise StopIteration


def run_lbfgsb(tracker: BestTracker, x0: np.ndarray, bounds, max_iter: int,
               progress: tuple[int, float] | None = None) -> None:
    """Minimise from x0 in the box; the tracker keeps the best point evaluated.
    ``progress = (window, rtol)`` ends the run early by the Progress rule."""
    extra = {} if progress is None else {"callback": Progress(*progress)}
    res = minimize(tracker, x0, jac=True, method="L-BFGS-B", bounds=bounds,
                   options={"maxiter": int(max_iter)}, **extra)
    # the optimiser's final point is normally among the tracked ones; evaluate it to be sure
    x = np.asarray(res.x, dtype=float)
    if x.shape == x0.shape and np.all(np.isfinite(x)):
        tracker(clip_to(x, bounds))
