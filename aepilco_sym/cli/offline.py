"""``aepilco fit-gp SYSTEM DATA --out MODEL`` and ``aepilco optimise MODEL --to DIR``: a
policy from logged transitions, without a simulator (runs/offline.py)."""

from __future__ import annotations

from pathlib import Path

from ..learning.optimizer import METHODS as OPTIMIZERS
from ..policy.make import POLICY_KINDS
from ..problems import load_problem
from ..runs.offline import fit_model, optimise_on_model
from .args import int_at_least
from .run import SYSTEM_HELP


def add_parsers(sub) -> None:
    fg = sub.add_parser("fit-gp", help="train the dynamics GP on logged transitions",
                        description="Train the dynamics GP of SYSTEM on transitions (x, u, "
                        "x_next) from an .npz (arrays x, u, x_next) or a .csv whose header "
                        "names the state columns, the action columns and each state name "
                        "with _next; write it to a model folder.")
    fg.add_argument("system", help=SYSTEM_HELP)
    fg.add_argument("data", type=Path, help="DATA.npz or DATA.csv")
    fg.add_argument("--out", type=Path, required=True, metavar="MODEL",
                    help="the model folder to write (new or empty)")
    fg.add_argument("--seed", type=int_at_least("--seed", 0), default=0)
    fg.add_argument("--force", action="store_true", help="replace an earlier model folder")
    op = sub.add_parser("optimise", help="optimise a policy on a fitted GP, no simulator",
                        description="Optimise a policy on the GP of a model folder (the "
                        "summed predicted cost from the system's start distribution) and "
                        "export it, with its predicted cost curve, into DIR.")
    op.add_argument("model", type=Path, help="a folder written by aepilco fit-gp")
    op.add_argument("--to", type=Path, required=True, metavar="DIR",
                    help="the export folder to write (new or empty)")
    op.add_argument("--policy", choices=POLICY_KINDS, default="rbf")
    op.add_argument("--n-centres", type=int_at_least("--n-centres"), default=None)
    op.add_argument("--optimizer", choices=OPTIMIZERS, default="bfgs-wp")
    op.add_argument("--max-iter", type=int_at_least("--max-iter"), default=150,
                    help="line searches")
    op.add_argument("--seed", type=int_at_least("--seed", 0), default=0)
    op.add_argument("--no-noisy-input", dest="noisy_input", action="store_false",
                    help="predict the policy on the latent state, as the original package "
                    "(default: on noisy observations, as aepilco run)")
    op.add_argument("--force", action="store_true", help="replace an earlier export")
    op.add_argument("--no-plots", action="store_true", help="skip predicted_cost.png")


def cmd_fit_gp(a, ap) -> int:
    try:
        gp = fit_model(load_problem(a.system), a.data, a.out, seed=a.seed, force=a.force)
    except ValueError as exc:  # bad data, system or folder (RunFolderError, PolicyFileError)
        ap.error(str(exc))
    what = "FITC GP on inducing inputs" if gp.sparse else "GP on points"
    print(f"{a.out}: {what.replace(' on ', f' on {gp.N} ')}, {gp.D} inputs, {gp.E} outputs")
    return 0


def cmd_optimise(a, ap) -> int:
    try:
        s = optimise_on_model(a.model, a.to, policy=a.policy, n_centres=a.n_centres,
                              method=a.optimizer, max_iter=a.max_iter, seed=a.seed,
                              noisy_input=a.noisy_input, force=a.force,
                              plot=not a.no_plots)
    except ValueError as exc:
        ap.error(str(exc))
    print(f"{a.to}: {a.policy} policy, predicted J {s['J0']:.3f} -> {s['J']:.3f} after "
          f"{s['n_iter']} iterations ({s['status']}); load it with "
          f"aepilco_sym.load_policy({str(a.to)!r})")
    return 0
