"""Full BFGS with a Wolfe-Powell line search: the search the original PILCO package uses for
policies with fewer than 1000 parameters, written here from its description.

Each iteration minimises along s = -H g (H the inverse-Hessian estimate, explicit n x n) by a
line search that brackets and interpolates under the Wolfe-Powell conditions

    f(x + z s) <= f(x) + rho z d0    (sufficient decrease; rho = 0: any decrease)
    |g(x + z s) . s| <= sig |d0|      (curvature; sig = 0.5 is loose)

with d0 = g(x) . s < 0. While the slope is still steeply negative the step is extrapolated by
a cubic fit, at most ``ext`` times the current step per evaluation; once a bracket exists, a
quadratic or cubic fit interpolates, kept a fraction ``intp`` away from the bracket's ends. A
line search gets at most ``max_evals`` evaluations. Its first trial step is the previous
accepted step times the ratio of the previous to the new initial slope, at most ``ratio``
(the first line search, along -g, tries 1 / (1 + |g|^2)). After an accepted step H is updated
by the BFGS formula (y^T s > 0 holds there by the curvature condition). A failed line search
restarts from the last point with H = I (steepest descent); two failures in a row end the
search. The other WolfeSettings are the variants measured against these (the issue notes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """a . b by numpy's pairwise summation, not BLAS: BLAS picks kernels by its thread
    setting, and a search this sensitive to round-off must not depend on it."""
    return float(np.sum(a * b))


def _matvec(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A b without BLAS (see _dot)."""
    return np.sum(A * b, axis=1)


@dataclass(frozen=True)
class WolfeSettings:
    """Line-search constants (defaults: the original package's values as described)."""

    rho: float = 0.0  # sufficient-decrease margin
    sig: float = 0.5  # curvature tolerance, |d(z)| <= sig |d0|
    ext: float = 5.0  # largest extrapolation factor per evaluation
    intp: float = 0.1  # new points keep this fraction of the bracket away from its ends
    max_evals: int = 30  # evaluations per line search
    ratio: float = 10.0  # next first trial step: previous step x slope ratio, at most this
    step_rule: str = "ratio"  # "ratio" (as the original) or "unit" (z = 1, textbook BFGS)
    scale_h0: bool = False  # size H0 by y^T s / y^T y after the first step (Nocedal-Wright)
    restart_every: int | None = None  # forget H (steepest descent) every so many line searches


def _cubic_min(a, fa, da, b, fb, db) -> float:
    """Minimiser of the cubic with values fa, fb and slopes da, db at steps a, b (Nocedal &
    Wright Eq. 3.59), or nan where that cubic has none."""
    if a == b:
        return math.nan
    d1 = da + db - 3 * (fa - fb) / (a - b)
    disc = d1 * d1 - da * db
    if not (disc >= 0 and math.isfinite(disc)):
        return math.nan
    d2 = math.copysign(math.sqrt(disc), b - a)
    den = db - da + 2 * d2
    return b - (b - a) * (db + d2 - d1) / den if den != 0 else math.nan


class _Search:
    """One line search's evaluations: the budget, the Wolfe tests and the best point."""

    def __init__(self, fg, x, f0, d0, s, cfg: WolfeSettings):
        self.fg, self.x, self.f0, self.d0, self.s, self.cfg = fg, x, f0, d0, s, cfg
        self.n = 0
        self.best = None  # (z, x, f, g) of the lowest value seen

    def __call__(self, z):
        xz = self.x + z * self.s
        fz, gz = self.fg(xz)
        self.n += 1
        if self.best is None or fz < self.best[2]:
            self.best = (z, xz, fz, gz)
        return (z, fz, _dot(gz, self.s)), xz, gz

    def decreases(self, pt) -> bool:
        return pt[1] <= self.f0 + self.cfg.rho * pt[0] * self.d0

    def flat(self, pt) -> bool:
        return abs(pt[2]) <= -self.cfg.sig * self.d0

    def left(self) -> bool:
        return self.n < self.cfg.max_evals


def line_search(fg, x, f0, g0, s, z, cfg: WolfeSettings):
    """Wolfe-Powell line search from x along s with first trial step z.

    ``fg(x) -> (f, g)``. Bracketing by extrapolation, then zooming by interpolation (Nocedal
    & Wright Algorithms 3.5 and 3.6, with the safeguards of the module docstring). Returns
    (ok, x_new, f_new, g_new, n_evals): ok says whether the Wolfe-Powell conditions hold at
    x_new; otherwise x_new is the best point evaluated (or x if none was lower).
    """
    d0 = _dot(g0, s)
    ls = _Search(fg, x, f0, d0, s, cfg)
    prev = (0.0, f0, d0)
    while ls.left():
        pt, xz, gz = ls(z)
        if not ls.decreases(pt) or (ls.n > 1 and pt[1] >= prev[1]):
            return _zoom(ls, prev, pt)
        if ls.flat(pt):
            return True, xz, pt[1], gz, ls.n
        if pt[2] >= 0:
            return _zoom(ls, pt, prev)
        znew = _cubic_min(*prev, *pt)  # extrapolate: a step beyond z, at most ext * z
        lo, hi = z + cfg.intp * (z - prev[0]), cfg.ext * z
        z = znew if math.isfinite(znew) and lo <= znew <= hi else hi
        prev = pt
    return _failed(ls, x, f0, g0)


def _zoom(ls: _Search, lo, hi):
    """Shrink the bracket [lo, hi] (lo: the end with sufficient decrease and the lower
    value) until a point satisfies both conditions or the budget is spent."""
    while ls.left():
        a, b = sorted((lo[0], hi[0]))
        gap = ls.cfg.intp * (b - a)
        z = _cubic_min(*lo, *hi)
        if not math.isfinite(z):
            z = (a + b) / 2
        pt, xz, gz = ls(min(max(z, a + gap), b - gap))
        if not ls.decreases(pt) or pt[1] >= lo[1]:
            hi = pt
        else:
            if ls.flat(pt):
                return True, xz, pt[1], gz, ls.n
            if pt[2] * (hi[0] - lo[0]) >= 0:
                hi = lo
            lo = pt
    return _failed(ls, ls.x, ls.f0, None)


def _failed(ls: _Search, x, f0, g0):
    if ls.best is not None and ls.best[2] < f0:
        _, xb, fb, gb = ls.best
        return False, xb, fb, gb, ls.n
    return False, x, f0, g0, ls.n


def bfgs_wolfe(fg, x0, max_iter: int, cfg: WolfeSettings | None = None, stop=None):
    """Minimise ``fg(x) -> (f, g)`` from x0 with at most ``max_iter`` line searches.

    ``stop(n_iter, f) -> bool``, asked after each line search, may end the search early
    (a progress rule). Returns (x, f, n_iter, status). ``fg`` is normally a
    util.tracker.BestTracker, which keeps the best point evaluated.
    """
    cfg = WolfeSettings() if cfg is None else cfg
    x = np.array(x0, dtype=float)
    f, g = fg(x)
    n = x.size
    H = np.eye(n)
    scaled = False
    failed_before = False
    z = 1.0 / (1.0 + _dot(g, g))  # first step: steepest descent, a cautious length
    d_prev = None
    status = "iteration limit"
    it = 0
    while it < max_iter:
        if not np.all(np.isfinite(g)) or _dot(g, g) == 0.0:
            status = "zero or non-finite gradient"
            break
        if cfg.restart_every and it and it % cfg.restart_every == 0:
            H, scaled = np.eye(n), False
        s = -_matvec(H, g)
        if _dot(g, s) >= 0:  # not a descent direction (round-off in H): restart
            H, scaled = np.eye(n), False
            s = -g
        d = _dot(g, s)
        if d_prev is not None and cfg.step_rule == "ratio":
            z = z * min(cfg.ratio, d_prev / d)
        it += 1
        ok, x1, f1, g1, _ = line_search(fg, x, f, g, s, z, cfg)
        if ok:
            step, y = x1 - x, g1 - g
            ys = _dot(y, step)
            if ys > 0:
                if cfg.scale_h0 and not scaled:  # size H0 by the first curvature pair
                    H *= ys / _dot(y, y)
                    scaled = True
                r = 1.0 / ys
                Hy = _matvec(H, y)
                H += (r * r * _dot(y, Hy) + r) * np.outer(step, step) \
                    - r * (np.outer(Hy, step) + np.outer(step, Hy))
            z_used = float(np.linalg.norm(step) / np.linalg.norm(s))
            x, f, g = x1, f1, g1
            z, d_prev = (z_used, d) if cfg.step_rule == "ratio" else (1.0, None)
            failed_before = False
            if stop is not None and stop(it, f):
                status = "stalled"
                break
            continue
        if f1 < f:  # no Wolfe point, but a decrease: keep it
            x, f, g = x1, f1, g1 if g1 is not None else g
        if failed_before:
            status = "line search failed twice"
            break
        failed_before = True
        H, scaled = np.eye(n), False
        z, d_prev = 1.0 / (1.0 + _dot(g, g)), None
    return x, f, it, status
