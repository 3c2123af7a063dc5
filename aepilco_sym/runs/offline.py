"""Learning from logged transitions, without a simulator: a dynamics GP trained on a user's
data (``fit_model``, a model folder) and a policy optimised on that GP alone
(``optimise_on_model``, written as a policy export with its predicted cost curve).

Transitions (``read_transitions``), n rows: the ODE state x (n, D0), the action u (n, U) held
for one dt, and the state x_next (n, D0) one dt later, in the system's units and order
(angles unwrapped, radians). Either an .npz with the arrays ``x``, ``u`` and ``x_next``, or a
.csv whose header row names its columns: each state name, each action name, and each state
name with ``_next`` (any order, nothing else), e.g. for the cart pole
``x,xd,thd,th,u,x_next,xd_next,thd_next,th_next``.

A model folder holds model.json (the system as a run folder names it, the data file, n, the
seed, whether FITC) and model.npz (the GP's data X (n, D) = [policy inputs of x; u], Y (n, E)
= x_next - x, its hyperparameters hyp (D+2, E) and, for FITC, inducing inputs Xu (Mu, D)).
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from .._version import __version__
from ..gp.model import GaussianProcess, fit_gp, fitc_from_hyp, gp_from_hyp
from ..gp.settings import GPTrainSettings
from ..learning.config import LearnerConfig
from ..learning.optimizer import optimize_policy
from ..objective.numeric import make_objective
from ..policy.make import make_policy
from ..problems.base import Problem
from ..util.validate import as_array
from .export import check_target, json_text, write_export, write_folder
from .folder import load_saved_problem, problem_source
from .plots import plot_predicted_cost
from .shipped import PolicyFileError

MODEL_JSON, MODEL_NPZ = "model.json", "model.npz"


def read_transitions(path, problem: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x (n, D0), u (n, U), x_next (n, D0) from an .npz or .csv file (module docstring).
    ValueError naming the file and the column or array otherwise."""
    path = Path(path)
    D0, U = problem.n_state, problem.n_actions
    if path.suffix not in (".npz", ".csv"):
        raise ValueError(f"{path}: transitions must be an .npz or a .csv file")
    if not path.is_file():
        raise ValueError(f"{path} does not exist")
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                arrs = {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError) as exc:
            raise ValueError(f"{path} cannot be read: {exc}") from None
        missing = [k for k in ("x", "u", "x_next") if k not in arrs]
        if missing:
            raise ValueError(f"{path} has no array {', '.join(missing)} (it holds "
                             f"{sorted(arrs)}; needs x, u, x_next)")
        x = as_array(arrs["x"], f"{path}: x", ("n", D0))
        u = as_array(arrs["u"], f"{path}: u", (len(x), U))
        x_next = as_array(arrs["x_next"], f"{path}: x_next", (len(x), D0))
        return x, u, x_next
    names = [*problem.state_names, *problem.action_names,
             *(f"{s}_next" for s in problem.state_names)]
    header = [h.strip() for h in path.read_text().split("\n", 1)[0].split(",")]
    missing = [n for n in names if n not in header]
    extra = [h for h in header if h not in names]
    if missing or extra or len(header) != len(names):
        raise ValueError(f"{path}: the header must name the columns {', '.join(names)} (any "
                         f"order); missing {missing or 'none'}, not known {extra or 'none'}")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    data = as_array(data, f"{path}: the data rows", ("n", len(names)))
    col = {h: data[:, j] for j, h in enumerate(header)}
    return tuple(np.column_stack([col[n] for n in part]) for part in
                 (names[:D0], names[D0:D0 + U], names[D0 + U:]))


def fit_model(problem: Problem, data, out, *, seed: int = 0, force: bool = False,
              settings: LearnerConfig | None = None) -> GaussianProcess:
    """Train the dynamics GP of ``problem`` on the transitions in the file ``data`` (FITC
    with problem.n_inducing inputs when there are more rows) and write the model folder
    ``out`` (atomically; an existing one only with ``force``). Returns the GP."""
    out = Path(out)
    check_target(out, force, MODEL_JSON, "GP model")
    x, u, x_next = read_transitions(data, problem)
    X, Y = problem.gp_inputs(x, u), x_next - x
    cfg = LearnerConfig() if settings is None else settings
    sparse = len(X) > problem.n_inducing
    gp = fit_gp(X, Y, seed=seed, n_inducing=problem.n_inducing, settings=GPTrainSettings(
        max_iter=cfg.fitc_max_iter if sparse else cfg.gp_max_iter))
    arrays = {"X": X, "Y": Y, "hyp": gp.hyp} | ({"Xu": gp.X} if gp.sparse else {})
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    meta = {"problem": problem.name, "problem_source": problem_source(problem),
            "problem_settings": problem.settings(), "data": str(Path(data).resolve()),
            "n": len(X), "seed": seed, "sparse": gp.sparse, "aepilco_sym_version": __version__}
    write_folder(out, {MODEL_JSON: json_text(meta).encode(), MODEL_NPZ: buf.getvalue()})
    return gp


def load_model(folder, problem: Problem | None = None) -> tuple[Problem, GaussianProcess]:
    """The system and the GP of a model folder (no training: the saved hyperparameters)."""
    folder = Path(folder)
    try:
        meta = json.loads((folder / MODEL_JSON).read_text())
        with np.load(folder / MODEL_NPZ, allow_pickle=False) as z:
            arr = {k: z[k] for k in z.files}
        X, Y, hyp = arr["X"], arr["Y"], arr["hyp"]
    except (OSError, ValueError, KeyError) as exc:
        raise PolicyFileError(f"{folder}: no readable GP model there ({exc})") from None
    p = problem if problem is not None else load_saved_problem(
        meta.get("problem"), meta.get("problem_source"), meta.get("problem_settings"))
    gp = fitc_from_hyp(X, Y, arr["Xu"], hyp) if meta.get("sparse") else gp_from_hyp(X, Y, hyp)
    return p, gp


def optimise_on_model(model, out, *, policy: str = "rbf", n_centres: int | None = None,
                      method: str = "bfgs-wp", max_iter: int = 150, seed: int = 0,
                      noisy_input: bool = True, force: bool = False, plot: bool = True
                      ) -> dict:
    """Optimise a policy on the GP of the model folder ``model`` alone (PILCO's J: the
    summed predicted cost from the system's start distribution; ``noisy_input`` as the
    learner's default: the policy predicted on noisy observations) and export it into ``out``
    with optimise.json (J before and after, the search's status, the predicted cost E[c_t]
    and its std, t = 1..H, theta) and predicted_cost.png. Returns optimise.json's content."""
    out = Path(out)
    check_target(out, force)
    p, gp = load_model(model)
    obj = make_objective(p, None, None, gp=gp, seed=seed,
                         policy=make_policy(p, policy, n_centres), noisy_input=noisy_input)
    res = optimize_policy(obj, obj.initial_params(), method=method, max_iter=max_iter)
    parts = obj.breakdown(res.theta)
    std = np.sqrt(np.maximum(parts["Vc"], 0))
    summary = {"model": str(Path(model).resolve()), "policy": policy,
               "n_centres": obj.policy.nc if policy == "rbf" else None, "method": method,
               "max_iter": max_iter, "seed": seed, "noisy_input": bool(noisy_input),
               "J0": res.J0, "J": res.J,
               "status": res.status, "n_iter": res.n_iter,
               "pred_cost": parts["Ec"].tolist(), "pred_cost_std": std.tolist(),
               "theta": res.theta.tolist()}
    extra = {"optimise.json": json_text(summary).encode()}
    if plot:
        buf = io.BytesIO()
        plot_predicted_cost(parts["Ec"], std, p, buf, f"{p.name}: predicted cost on the GP "
                            f"model (J = {res.J:.3f})")
        extra["predicted_cost.png"] = buf.getvalue()
    write_export(out, p, obj.policy, res.theta, model, extra=extra)
    return summary
