"""RGB frames of a mechanism: ``problem.draw(x)`` (points (k, 2)) joined by lines, drawn on a
matplotlib Agg canvas (no pyplot, no window), for ``ProblemEnv.render``."""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..problems.base import Problem

#: frame size in pixels (width, height); the view is twice as wide as it is high
WIDTH, HEIGHT = 320, 160
DPI = 80


def points(problem: Problem, x) -> np.ndarray:
    """problem.draw(x) as a float array (k, 2); ValueError naming the problem otherwise."""
    pts = np.asarray(problem.draw(x), float)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise ValueError(f"problem {problem.name!r}: draw(x) must return finite points (k, 2), "
                         f"got shape {pts.shape}")
    return pts


class MechanismCanvas:
    """``frame(x)`` -> (HEIGHT, WIDTH, 3) uint8 image of the mechanism at ODE state x (D0,).

    The view is fixed, centred on the origin: half-height R = 1.2 (the mechanism's reach at
    the start state mu0) + 0.1, half-width 2 R (a cart that leaves it is cut off).
    """

    def __init__(self, problem: Problem):
        if problem.draw is None:
            raise ValueError(f"problem {problem.name!r} has no draw function to render")
        self.problem = problem
        pts = points(problem, problem.m0)
        reach = 1.2 * float(np.max(np.linalg.norm(pts - pts[0], axis=1))) + 0.1
        self._fig = Figure(figsize=(WIDTH / DPI, HEIGHT / DPI), dpi=DPI)
        self._canvas = FigureCanvasAgg(self._fig)
        ax = self._fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.set(xlim=(-2 * reach, 2 * reach), ylim=(-reach, reach))
        ax.axis("off")
        ax.axhline(0.0, color="0.8", lw=1)
        (self._line,) = ax.plot([], [], "-o", color="tab:blue", lw=3, ms=6)

    def frame(self, x) -> np.ndarray:
        pts = points(self.problem, x)
        self._line.set_data(pts[:, 0], pts[:, 1])
        self._canvas.draw()
        return np.asarray(self._canvas.buffer_rgba())[..., :3].copy()
