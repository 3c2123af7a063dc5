"""An objective's J and dJ/dtheta through its generated, compiled C (objective_c.py).

The library is compiled once per shape (N, H, policy, sign, noisy input, backend, flags) into
the package's cache (native/build.py: file name = shapes + hash of sources, flags, compiler,
CPU), loaded with ``casadi.external``, and kept loaded for the process
(``compiled_value_grad``), so later trials and processes only load it.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from ..native.build import cached_library
from ..objective.numeric import mean_value_grad
from ..problems.base import Problem
from ..util.validate import as_array
from .objective_c import DEFAULT_FLAGS, generate_objective

#: Loaded libraries of this process: (problem, policy, N, H, sign, noisy input, backend, flags)
#: -> (Function, library).
_LOADED: dict = {}


def compiled_value_grad(problem: Problem, policy, N: int, H: int, *, literal_sign: bool,
                        backend: str = "compiled", flags: tuple[str, ...] | None = None,
                        noisy_input: bool = False) -> tuple[ca.Function, Path]:
    """Loaded compiled (J, dJ/dtheta) Function and its library; compiled once per shape."""
    flags = DEFAULT_FLAGS[backend] if flags is None else tuple(flags)
    key = (problem, policy, int(N), int(H), bool(literal_sign), bool(noisy_input), backend,
           flags)
    if key not in _LOADED:
        gen = generate_objective(problem, int(N), policy=policy, H=int(H),
                                 literal_sign=literal_sign, backend=backend,
                                 noisy_input=bool(noisy_input))
        so = cached_library(gen.name, gen.sources(flags))
        _LOADED[key] = (ca.external(gen.name, str(so)), so)
    return _LOADED[key]


def infer_literal_sign(objective) -> bool:
    """Sign of an objective's exploration term: its ``literal_sign``, else read off its
    breakdown at alpha = 1."""
    known = getattr(objective, "literal_sign", None)
    if known is not None:
        return bool(known)
    data = objective.data_args()
    data[-1] = ca.DM(1.0)
    J, Ec, _, LD = objective.functions.breakdown(objective.initial_params(), *data)[:4]
    ld = float(ca.sum1(LD))
    if abs(ld) < 1e-8:
        raise ValueError("cannot tell the objective's sign (sum ln|Sigma_t| = 0); "
                         "pass literal_sign explicitly")
    s = (float(J) - float(ca.sum1(Ec))) / ld
    if abs(abs(s) - 1) > 1e-6:
        raise ValueError(f"objective is not sum E[c] +- alpha sum ln|Sigma| (ratio {s})")
    return s > 0


class CompiledObjective:
    """An objective.Objective's J and dJ/dtheta through generated, compiled C.

    Same ``value_and_grad(theta)`` / ``n_params`` / ``initial_params()`` as Objective; other
    attributes (breakdown, policy, gp, functions, ...) are the wrapped objective's. The C is
    generated for the objective's sign and ``noisy_input``.
    """

    def __init__(self, objective, *, backend: str = "compiled",
                 flags: tuple[str, ...] | None = None, literal_sign: bool | None = None):
        self.objective = objective
        self.literal_sign = (infer_literal_sign(objective) if literal_sign is None
                             else bool(literal_sign))
        self.backend = backend
        self.flags = DEFAULT_FLAGS[backend] if flags is None else tuple(flags)
        self.function, self.library = compiled_value_grad(
            objective.problem, objective.policy, objective.gp.N, objective.H,
            literal_sign=self.literal_sign, backend=backend, flags=self.flags,
            noisy_input=objective.noisy_input)
        self._data = objective.data_args()
        self._starts = objective.start_data()  # one list, or one per start component

    @property
    def n_params(self) -> int:
        return self.objective.n_params

    @property
    def H(self) -> int:
        return self.objective.H

    def initial_params(self) -> np.ndarray:
        return self.objective.initial_params()

    def value_and_grad(self, theta) -> tuple[float, np.ndarray]:
        """J (float) and dJ/dtheta (n_params,) at theta (n_params,), compiled."""
        th = ca.DM(as_array(theta, "theta", (self.n_params,)))
        return mean_value_grad(self.function, th, self._starts)

    def value(self, theta) -> float:
        return self.value_and_grad(theta)[0]

    def data_args(self) -> list:
        return list(self._data)

    def __getattr__(self, name):
        if name == "objective":  # not yet set (e.g. during unpickling)
            raise AttributeError(name)
        return getattr(self.objective, name)
