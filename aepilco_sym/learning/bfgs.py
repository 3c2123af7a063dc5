"""Full BFGS with a Wolfe-Powell line search: the search the original PILCO package uses for
policies with fewer than 1000 parameters (its minimize.m in BFGS mode), written anew from the
algorithm. On the shared cart-pole instance its J after each line search equals the
original's to 4 digits for the first 12 line searches, then round-off takes the two apart.

Each iteration minimises along s = -H g (H the inverse-Hessian estimate, explicit n x n,
H0 = I) with d0 = g . s < 0. A trial step z (x + z s) is classified by the Wolfe-Powell
conditions with rho = 0 (no sufficient-decrease margin) and a loose sig = 0.5:

    "high"   f(z) > f0 + rho z d0
    "steep"  not high, slope d(z) < sig d0         (still descending fast: go further)
    "rising" not high, slope d(z) > -sig d0        (overshot the minimum)
    "wolfe"  not high, |d(z)| <= -sig d0            (accept)

Extrapolation: while a trial is "steep", the next one is the minimiser of the cubic through
the last two points, kept between 1 + intp and ext times their distance beyond the older one
(ext = 5: a step grows at most ~5x per evaluation). Interpolation: the bracket [lo, hi] (lo
the last point that was neither high nor rising) shrinks by the cubic through its ends, kept a
fraction intp = 0.1 inside it; each round first asks whether the bracket end with the lower
value is a Wolfe point. A line search has at most max_evals = 30 evaluations and returns that
end of its final bracket, which may be the start (a failure). The first trial step of a line
search is the previous one's accepted step z, limited to [1e-7, 1] / |s| (a step of length at
most 1 in parameter space); the first line search tries 1 / (1 + |g|^2). After a Wolfe step H takes
the BFGS update (y^T s > 0 holds there by the curvature condition); after a failed line
search the search goes on from its best point with H kept. Two failures in a row end the
original's search; here they restart it once from the best point (H = I and the first line
search's step), and end it only if the restart's own first two line searches fail too.
``WolfeSettings`` holds these constants and the variants measured against them.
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
    search: str = "original"  # line search: "original" (line_search) or "zoom"
    step_rule: str = "previous"  # first trial step: "previous" accepted z (the original's),
    # or "ratio": previous z times the ratio of the previous to the new initial slope
    # (Nocedal-Wright Eq. 3.60), at most ``ratio``, with no length limit
    ratio: float = 10.0
    reset_on_failure: bool = False  # forget H (steepest descent) after a failed line search
    restart: bool = True  # after two failures in a row, start afresh (H = I, first step)
    # instead of stopping; a restart whose first two line searches fail ends the search


HIGH, STEEP, RISING, WOLFE = "high", "steep", "rising", "wolfe"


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


class _Point:
    """A trial step z along s: value, slope and the evaluated point."""

    __slots__ = ("z", "f", "d", "x", "g")

    def __init__(self, z, f, d, x, g):
        self.z, self.f, self.d, self.x, self.g = z, f, d, x, g


def line_search(fg, x, f0, g0, s, z, cfg: WolfeSettings):
    """Wolfe-Powell line search from x along s with first trial step z (module docstring).

    ``fg(x) -> (f, g)``. Returns (ok, z_end, x_new, f_new, g_new, n_evals): ok says whether
    the Wolfe-Powell conditions hold at x_new = x + z_end s, the lower end of the final
    bracket (x itself with z_end = 0 when nothing lower than f0 was found).
    """
    d0 = _dot(g0, s)
    n = 0

    def kind(p: _Point) -> str:
        if p.f > f0 + cfg.rho * p.z * d0:
            return HIGH
        if p.d < cfg.sig * d0:
            return STEEP
        return RISING if p.d > -cfg.sig * d0 else WOLFE

    def probe(zt: float) -> _Point:
        nonlocal n
        n += 1
        xz = x + zt * s
        fz, gz = fg(xz)
        return _Point(zt, fz, _dot(gz, s), xz, gz)

    older = low = _Point(0.0, f0, d0, x, g0)
    high = probe(z)
    while kind(high) == STEEP and n < cfg.max_evals:  # extrapolate
        older, low = low, high
        width = low.z - older.z
        w = _cubic_min(0.0, 0.0, older.d, width, low.f - older.f, low.d)
        if not (math.isfinite(w) and width <= w <= cfg.ext * width):
            w = cfg.ext * width
        high = probe(older.z + max(w, (1 + cfg.intp) * width))
    while True:  # interpolate in [low, high]
        best = high if high.f < low.f else low
        if kind(best) == WOLFE or n >= cfg.max_evals:
            break
        width = high.z - low.z
        w = _cubic_min(0.0, 0.0, low.d, width, high.f - low.f, high.d)
        if not (math.isfinite(w) and 0 <= w <= width):
            w = width / 2
        mid = probe(low.z + min(max(w, cfg.intp * width), (1 - cfg.intp) * width))
        k = kind(mid)
        if k == HIGH or (k != STEEP and mid.d > 0):
            high = mid
        else:
            low = mid
    return kind(best) == WOLFE, best.z, best.x, best.f, best.g, n


class _Search:
    """One line search's evaluations: the budget, the Wolfe tests and the best point."""

    def __init__(self, fg, x, f0, g0, d0, s, cfg: WolfeSettings):
        self.fg, self.x, self.f0, self.g0, self.d0, self.s = fg, x, f0, g0, d0, s
        self.cfg = cfg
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


def zoom_line_search(fg, x, f0, g0, s, z, cfg: WolfeSettings):
    """Wolfe-Powell line search from x along s with first trial step z.

    ``fg(x) -> (f, g)``. Bracketing by extrapolation, then zooming by interpolation (Nocedal
    & Wright Algorithms 3.5 and 3.6, with the safeguards of the module docstring). Returns
    (ok, x_new, f_new, g_new, n_evals): ok says whether the Wolfe-Powell conditions hold at
    x_new; otherwise x_new is the best point evaluated (or x if none was lower).
    """
    d0 = _dot(g0, s)
    ls = _Search(fg, x, f0, g0, d0, s, cfg)
    prev = (0.0, f0, d0)
    while ls.left():
        pt, xz, gz = ls(z)
        if not ls.decreases(pt) or (ls.n > 1 and pt[1] >= prev[1]):
            return _zoom(ls, prev, pt)
        if ls.flat(pt):
            return _done(ls, xz, pt[1], gz)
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
                return _done(ls, xz, pt[1], gz)
            if pt[2] * (hi[0] - lo[0]) >= 0:
                hi = lo
            lo = pt
    return _failed(ls, ls.x, ls.f0, ls.g0)


def _done(ls: _Search, x1, f1, g1):
    # z from the step actually taken, as this search always measured it (bit for bit)
    z = float(np.linalg.norm(x1 - ls.x) / np.linalg.norm(ls.s))
    return True, z, x1, f1, g1, ls.n


def _failed(ls: _Search, x, f0, g0):
    if ls.best is not None and ls.best[2] < f0:
        zb, xb, fb, gb = ls.best
        return False, zb, xb, fb, gb, ls.n
    return False, 0.0, x, f0, g0, ls.n


def bfgs_wolfe(fg, x0, max_iter: int, cfg: WolfeSettings | None = None, stop=None):
    """Minimise ``fg(x) -> (f, g)`` from x0 with at most ``max_iter`` line searches.

    ``stop(n_iter, f) -> bool``, asked after each successful line search, may end the search
    early (a progress rule). Returns (x, f, n_iter, status). ``fg`` is normally a
    util.tracker.BestTracker, which keeps the best point evaluated.
    """
    cfg = WolfeSettings() if cfg is None else cfg
    if cfg.step_rule not in ("previous", "ratio"):
        raise ValueError(f"step_rule must be 'previous' or 'ratio', got {cfg.step_rule!r}")
    if cfg.search not in SEARCHES:
        raise ValueError(f"search must be one of {tuple(SEARCHES)}, got {cfg.search!r}")
    search = SEARCHES[cfg.search]
    x = np.array(x0, dtype=float)
    f, g = fg(x)
    n = x.size
    H = np.eye(n)
    s = -g
    z = 1.0 / (1.0 - _dot(g, s))  # first step: steepest descent, a cautious length
    d_prev = None
    failed_before = restarted = False
    status = "iteration limit"
    it = 0
    while it < max_iter:
        d = _dot(g, s)
        if not (math.isfinite(d) and d < 0):  # zero gradient, or H lost definiteness
            if _dot(g, g) == 0.0 or not np.all(np.isfinite(g)):
                status = "zero or non-finite gradient"
                break
            H, s, d_prev = np.eye(n), -g, None  # round-off in H: steepest descent
            d = _dot(g, s)
        norm_s = math.sqrt(_dot(s, s))
        if cfg.step_rule == "previous":
            z = max(min(z, 1.0 / norm_s), 1e-7 / norm_s)
        elif d_prev is not None:
            z = z * min(cfg.ratio, d_prev / d)
        it += 1
        ok, z1, x1, f1, g1, _ = search(fg, x, f, g, s, z, cfg)
        if ok:
            step, y = x1 - x, g1 - g
            ys = _dot(y, step)
            if ys > 0:
                r = 1.0 / ys
                Hy = _matvec(H, y)
                H += (r * r * _dot(y, Hy) + r) * np.outer(step, step) \
                    - r * (np.outer(Hy, step) + np.outer(step, Hy))
            failed_before = restarted = False
        elif failed_before and (restarted or not cfg.restart):
            x, f, g = x1, f1, g1
            status = "line search failed twice"
            break
        elif failed_before:  # the original stops here; a fresh start costs two line searches
            x, f, g = x1, f1, g1
            H, s, restarted, failed_before = np.eye(n), -g1, True, False
            z, d_prev = 1.0 / (1.0 + _dot(g, g)), None
            continue
        else:
            failed_before = True
        x, f, g = x1, f1, g1
        z, d_prev = z1, d
        if not ok and cfg.reset_on_failure:  # steepest descent with the first step
            H, z, d_prev = np.eye(n), 1.0 / (1.0 + _dot(g, g)), None
        s = -_matvec(H, g)
        if ok and stop is not None and stop(it, f):
            status = "stalled"
            break
    return x, f, it, status


SEARCHES = {"original": line_search, "zoom": zoom_line_search}

#: The two searches by name (learning/optimizer.py): the original package's, and the one
#: this project measured as the better default for learning (the issue-13 notes): the
#: Nocedal-Wright zoom with the slope-ratio first step and steepest descent after a failure.
PRESETS = {"bfgs-wp-orig": WolfeSettings(),
           "bfgs-wp": WolfeSettings(search="zoom", step_rule="ratio", reset_on_failure=True,
                                    restart=False)}
