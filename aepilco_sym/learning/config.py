"""Settings of a learning run (``LearnerConfig``; what counts as success: records.SuccessRule).

The system itself is not a setting: ``learn(problem, config)`` takes the Problem object, and a
run folder stores where the problem came from beside the config (runs/folder.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields

from ..gp.settings import GPTrainSettings
from ..objective.constraints import CONSTRAINT_FORMS, risk_z
from ..objective.numeric import RUNTIME_BACKENDS
from ..objective.start_mixture import check_share
from ..objective.terms import EXPLORATION_MODES
from ..policy.make import POLICY_KINDS
from ..problems.base import Problem
from ..problems.constraints import ConstraintSet, canonical_spec
from ..util.validate import finite_scalar, integer
from .optimizer import METHODS as OPTIMIZERS
from .records import SuccessRule, TrialRecord, trials_to_success

METHODS = ("pilco", "aepilco")
#: When the start mixture applies (LearnerConfig.start_mixture_when).
MIXTURE_WHEN = ("solved", "always", "last")
#: The start mixture's share in a run that leaves it unset and has no chance constraints
#: (measured on paired final searches: bench/results/start-mixture/README.md).
DEFAULT_MIXTURE = 0.5

#: Settings renamed since run folders were first written: old name -> new name.
RENAMED = {"kernel": "backend", "compiled": "c_objective"}
#: Settings added, or whose default changed, after run folders were written without them: what
#: a saved config that lacks one meant (from_dict).
ABSENT = {"noisy_input": False, "stuck_trials": None, "fitc_ramp": False, "start_mixture": 0.0,
          "start_mixture_when": "solved", "feasible_polish": False, "mc_margin": None}
#: Values renamed since: setting -> {old value: new value}.
RENAMED_VALUES = {"optimizer": {"bfgs": "lbfgsb"}}


@dataclass(frozen=True)
class LearnerConfig:
    """Settings of one learning run (the system is passed to ``learn`` beside them)."""

    method: str = "pilco"
    """'pilco' (alpha = 0) or 'aepilco' (exploration weight alpha)."""
    alpha: float | str | None = None
    """AEPILCO's exploration weight (alpha_0 when decaying); None = the problem's
    ``default_alpha`` (the paper's value for the built-in systems); 'auto' = set at each trial
    by learning/auto_alpha.py (the 'normalised' and 'info-gain' terms only)."""
    exploration: str = "paper"
    """The term alpha weights (objective/terms.py): 'paper' (Eq. 12, sum_t ln|Sigma_t|),
    'normalised' (the same per step and state dimension, from the start policy's value) or
    'info-gain' (sum_t sum_a 1/2 ln(1 + E[var f_a] / sn_a^2))."""
    auto_fraction: float = 0.1
    """alpha 'auto': the exploration term's worth at the start policy, as a fraction of the
    expected cost there (learning/auto_alpha.py)."""
    alpha_decay: float | None = None
    """omega of alpha_t = alpha_0 exp(-omega t) (paper Eq. 20); None = fixed alpha."""
    literal_sign: bool = False
    """Use Eq. 12's printed sign (alpha > 0 penalises entropy) instead of rewarding entropy."""
    noisy_input: bool = True
    """Predict the policy acting on noisy observations: its input distribution gets the GP's
    noise variance / 2 per state (objective/propagate.py, step 2). Off = the original
    package's optimiser, whose policies may amplify observation noise (run folders written
    before this became the default read as off: ABSENT)."""
    trials: int = 10
    """Number of controlled trials after the random rollouts."""
    n_random: int = 1
    """Number of random rollouts before trial 1."""
    seed: int = 0
    """Seed (>= 0) of every random number of the run: trial k draws from
    default_rng([seed, k])."""
    optimizer: str = "bfgs-wp"
    """Policy search (learning/optimizer.py): 'bfgs-wp' (full BFGS with a Wolfe-Powell line
    search; the default), 'bfgs-wp-orig' (the original package's own BFGS search), 'lbfgsb'
    (scipy L-BFGS-B) or 'ipopt'."""
    max_iter: int = 150
    """Policy search budget per trial in line searches (the reference: 150); with
    ``stall_window`` it is the cap."""
    budget_ramp: int | None = None
    """Grow the budget with the trials: trial k searches ceil(max_iter k / budget_ramp) line
    searches until trial ``budget_ramp``, ``max_iter`` from then on (search_budget); None =
    ``max_iter`` at every trial. The first models are poor, and a deep search on them can
    settle the policy in a local minimum that later trials never leave."""
    stall_window: int | None = None
    """The BFGS searches only: end a search once this many line searches lowered J by less than
    ``stall_tol`` (relative); None = always use the whole budget."""
    stall_tol: float = 1e-3
    """Relative decrease of J over ``stall_window`` line searches that counts as progress."""
    fresh_start: bool = True
    """When a trial's search lowers J not at all (relative 1e-9: the warm start sits where the
    predicted cost is flat, e.g. every step's cost saturated at 1), search again from a fresh
    draw of the initial policy (random numbers default_rng([seed, k, 1])) and keep the lower
    J. Not for IPOPT, whose J may rise to reach the bounds. Runs whose searches always make
    progress are unchanged."""
    stuck_trials: int | None = 3
    """A run is stuck when its last ``stuck_trials`` controlled trials all failed and each
    search lowered J by less than ``stuck_rtol`` (relative to its start): the predicted cost
    is on a plateau the warm starts do not leave (the pendubot's hanging policies, J about 58
    of 60 for 40 trials). Each trial of a stuck run also searches from a fresh draw of the
    initial policy, as ``fresh_start`` does, and keeps the lower J; IPOPT too (since
    2026-12-20), keeping a feasible result before a lower J (its bounds first). None or 0 =
    off (run folders written before the setting read as off, IPOPT's included)."""
    stuck_rtol: float = 1e-2
    """Relative decrease of J per search below which a failed trial counts as stuck."""
    stuck_explore: float | None = None
    """PILCO only: once the run is stuck (``stuck_trials``), every trial until the first
    success optimises J plus the information-gain term, weighted by the 'auto' rule at this
    fraction of the expected cost (learning/auto_alpha.py), instead of the stuck rule's fresh
    starts: exploration on demand, where the model's own uncertainty is the only signal left
    on the plateau. None = off."""
    stuck_explore_once: bool = False
    """With ``stuck_explore``: a stuck run explores in every other trial and exploits in
    between (a trial explores when the run is stuck and the trial before it did not
    explore), instead of exploring in every trial until the first success."""
    start_mixture: float | None = None
    """lam in (0, 1): the policy search averages J over 2 D0 + 1 Gaussians that together are
    the start distribution, with the share lam of its variance in the spread of their means
    (objective/start_mixture.py). Moment matching from the one Gaussian N(m0, S0) cannot see
    a minority of starts the policy fails from; the mixture can, at 2 D0 + 1 times the cost
    per evaluation. 0 = off. None (the default) = DEFAULT_MIXTURE in a run without chance
    constraints and off in one with them (run folders written before this default read as
    off: ABSENT). With chance constraints every component keeps the bounds
    (Objective.constraint_values), so IPOPT sees K times the rows ('smooth' keeps that
    cheap)."""
    start_mixture_when: str = "last"
    """When the start mixture applies: 'last' (the default) = in the last trial of a run that
    has succeeded (trial ``trials``, or ``stop_after_success`` trials after the first
    success), whose policy is the one the run hands over: one search at the higher cost, and
    none in a run that never succeeds; 'solved' = from the trial after the run's first
    success (the search then makes a policy that works from most starts work from more);
    'always' = in every trial."""
    policy: str = "rbf"
    """Policy kind: 'rbf' (paper Eqs 18-19) or 'linear' (policy/)."""
    n_centres: int | None = None
    """RBF centres; None = the problem's setting."""
    backend: str = "auto"
    """Where the N-sized moment-matching work runs: 'auto', 'compiled' or 'graph'."""
    c_objective: bool = False
    """Optimise with the code-generated C objective (codegen.CompiledObjective, compiled once
    per shape and cached); same numbers, self-contained C."""
    gp_max_iter: int = 300
    """GP hyperparameter optimiser iterations (full GP)."""
    fitc_max_iter: int = 100
    """Iterations of the joint FITC optimisation (inducing inputs + hyperparameters)."""
    fitc_ramp: bool = True
    """Cap FITC's iterations at N points and M inducing inputs by the share of points the
    inducing inputs leave out: ceil(fitc_max_iter * (N - M) / M), the whole cap from N = 2M
    (False: fitc_max_iter at every N, as before 2026-12-20; folders written before read so).
    The first sparse fit starts from the full GP's hyperparameters with M of the N points
    as inducing inputs, which is exact at N = M, so it has little to learn; without the
    ramp it runs fitc_max_iter iterations at about 30x the full GP's cost per evaluation
    (cart pole, N = 320 against 280: bench/results/gp-training/switch-ramp.txt)."""
    gp_stop_window: int | None = None
    """GP training's progress rule (full GP and FITC): end a fit once this many L-BFGS-B
    iterations lowered its objective by less than ``gp_stop_rtol`` relative, so a warm refit
    that has little left to gain stops early; None = always run ``gp_max_iter`` /
    ``fitc_max_iter`` iterations (GPTrainSettings.stop_window)."""
    gp_stop_rtol: float = 1e-3
    """Relative decrease over ``gp_stop_window`` iterations that counts as progress."""
    success_threshold: float = 0.1
    success_hold: int = 10
    stop_after_success: int | None = None
    """End the run this many trials after its first successful trial (0 = at it); None =
    always run all ``trials``. Saves compute where only trials-to-success is wanted."""
    constraints: tuple | None = None
    """Chance constraints on the predicted states, each (state, lo, hi) or (weights, lo, hi,
    label) (problems/constraints.py): state a name or an index of the ODE state, or weights
    over the augmented state. None = the system's own (Problem.constraints); () = none."""
    risk: float = 0.05
    """Per-step risk eps in (0, 0.5): every constrained quantity stays in its bounds with
    predicted probability >= 1 - eps at each step (mean +- z std inside, z = Phi^-1(1 -
    eps/2); objective/constraints.py)."""
    constraint_form: str = "step"
    """IPOPT's rows (objective/constraints.py): 'step' (every step's margin), 'smooth' (a soft
    minimum per constraint) or 'cdf' (that of 1 - P(outside) / risk: objective/tail_mass.py)."""
    penalty_weight: float = 100.0
    """rho: with constraints, the BFGS searches and L-BFGS-B minimise J + rho P, P the summed
    Huber function of the negative margins in units of each half-width
    (objective/constraints.py); IPOPT takes the constraints as
    constraints, and minimises J + rho P only to restore an infeasible start
    (learning/constrained.py)."""
    feasible_polish: bool = True
    """IPOPT: carry a penalty point outside the bounds inside before IPOPT (constrained.polish),
    not by IPOPT's restoration (False: as before 2026-12-21; older folders read so)."""
    mc_check: int = 0
    """With chance constraints: after each search, this many closed-loop rollouts through the
    trial's GP (learning/gp_monte_carlo.py); while more than ``mc_share`` of them leave a
    bound, search again from the policy found with the per-step risk divided by 4, at most 3
    times (learning/mc_check.py). Moment matching's one Gaussian per step understates the
    tails that real violations come from; the samples do not. 0 = off."""
    mc_share: float = 0.01
    """The share of the Monte Carlo rollouts allowed to leave a bound (``mc_check``)."""
    mc_margin: float | None = 0.15
    """``mc_check``: a re-search whose J exceeds the first search's by more than this times H
    is rejected and ends the tightening (it gave up the task). None: no such guard."""

    def __post_init__(self):
        for name, allowed in (("method", METHODS), ("optimizer", OPTIMIZERS),
                              ("constraint_form", CONSTRAINT_FORMS),
                              ("start_mixture_when", MIXTURE_WHEN),
                              ("policy", POLICY_KINDS), ("backend", RUNTIME_BACKENDS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if self.exploration not in EXPLORATION_MODES:
            raise ValueError(f"exploration must be one of {EXPLORATION_MODES}, "
                             f"got {self.exploration!r}")
        if isinstance(self.alpha, str):
            if self.alpha != "auto":
                raise ValueError(f"alpha must be a number, None or 'auto', got {self.alpha!r}")
            if self.alpha_decay is not None:
                raise ValueError("alpha 'auto' anneals by its own rule; drop alpha_decay")
            if self.exploration == "paper" or self.method != "aepilco":
                raise ValueError("alpha 'auto' is a setting of method 'aepilco' with "
                                 "exploration 'normalised' or 'info-gain' (the paper's term "
                                 f"keeps the paper's weights), got method {self.method!r}, "
                                 f"exploration {self.exploration!r}")
        if not (finite_scalar(self.auto_fraction, "auto_fraction") > 0):
            raise ValueError(f"auto_fraction must be > 0, got {self.auto_fraction}")
        if self.exploration == "info-gain" and self.literal_sign:
            raise ValueError("literal_sign is a reading of the paper's term, not of 'info-gain'")
        if self.c_objective and self.exploration != "paper":
            raise ValueError("c_objective: the generated C objective carries the paper's term "
                             f"only, not exploration {self.exploration!r}")
        if self.c_objective and self.stuck_explore is not None:
            raise ValueError("c_objective: the generated C objective carries the paper's term "
                             "only, so stuck_explore's information-gain term cannot be added")
        for name in ("alpha", "alpha_decay"):
            if getattr(self, name) is not None and getattr(self, name) != "auto":
                finite_scalar(getattr(self, name), name)
        if self.alpha_decay is not None and self.alpha_decay < 0:
            raise ValueError(f"alpha_decay must be >= 0, got {self.alpha_decay}")
        if self.method == "pilco" and (self.alpha not in (None, 0.0)
                                       or self.alpha_decay is not None):
            raise ValueError("alpha and alpha_decay are settings of method 'aepilco', "
                             f"got alpha={self.alpha!r}, alpha_decay={self.alpha_decay!r} "
                             "with method 'pilco'")
        for name in ("trials", "n_random", "max_iter", "gp_max_iter", "fitc_max_iter"):
            integer(getattr(self, name), name)
        integer(self.seed, "seed", 0)
        if self.n_centres is not None:
            integer(self.n_centres, "n_centres")
            if self.policy != "rbf":
                raise ValueError(f"n_centres is a setting of the RBF policy, not of "
                                 f"{self.policy!r}")
        if self.budget_ramp is not None:
            integer(self.budget_ramp, "budget_ramp")
        if self.stall_window is not None:
            integer(self.stall_window, "stall_window")
            if not self.optimizer.startswith("bfgs-wp"):
                raise ValueError(f"stall_window is a setting of the BFGS searches, not of "
                                 f"optimizer {self.optimizer!r}")
        if not finite_scalar(self.stall_tol, "stall_tol") >= 0:
            raise ValueError(f"stall_tol must be >= 0, got {self.stall_tol}")
        if self.stop_after_success is not None:
            integer(self.stop_after_success, "stop_after_success", 0)
        if self.stuck_trials is not None:
            integer(self.stuck_trials, "stuck_trials", 0)
        if not finite_scalar(self.stuck_rtol, "stuck_rtol") >= 0:
            raise ValueError(f"stuck_rtol must be >= 0, got {self.stuck_rtol}")
        if self.stuck_explore is not None and not finite_scalar(
                self.stuck_explore, "stuck_explore") > 0:
            raise ValueError(f"stuck_explore must be > 0, got {self.stuck_explore}")
        if self.gp_stop_window is not None:
            integer(self.gp_stop_window, "gp_stop_window")
        if not finite_scalar(self.gp_stop_rtol, "gp_stop_rtol") >= 0:
            raise ValueError(f"gp_stop_rtol must be >= 0, got {self.gp_stop_rtol}")
        SuccessRule(self.success_threshold, self.success_hold)
        if self.constraints is not None:
            if isinstance(self.constraints, str) or not isinstance(self.constraints,
                                                                   Sequence):
                raise ValueError(f"constraints must be a sequence of (state, lo, hi), got "
                                 f"{self.constraints!r}")
            object.__setattr__(self, "constraints",
                               tuple(canonical_spec(c) for c in self.constraints))
        risk_z(self.risk)
        if not finite_scalar(self.penalty_weight, "penalty_weight") >= 0:
            raise ValueError(f"penalty_weight must be >= 0, got {self.penalty_weight}")
        if self.c_objective and self.constraints:
            raise ValueError("c_objective: the generated C objective has no constraints")
        if self.start_mixture is not None:
            check_share(self.start_mixture)
        integer(self.mc_check, "mc_check", 0)
        if not 0 < finite_scalar(self.mc_share, "mc_share") < 1:
            raise ValueError(f"mc_share must be in (0, 1), got {self.mc_share}")
        if self.mc_margin is not None and not finite_scalar(self.mc_margin, "mc_margin") >= 0:
            raise ValueError(f"mc_margin must be >= 0 or None, got {self.mc_margin}")

    def constraint_set(self, problem: Problem) -> ConstraintSet | None:
        """The run's constraints resolved against ``problem`` (None when there are none);
        ValueError naming an unknown state."""
        specs = problem.constraints if self.constraints is None else self.constraints
        if not specs:
            return None
        if self.c_objective:
            raise ValueError("c_objective: the generated C objective has no constraints")
        return problem.constraint_set(specs)

    def mixture_share(self, constrained: bool) -> float:
        """The start mixture's share lam when it applies, in a run with chance constraints
        or without them (0: never)."""
        if self.start_mixture is None:
            return 0.0 if constrained else DEFAULT_MIXTURE
        return float(self.start_mixture)

    def start_mixture_at(self, records: Sequence[TrialRecord], constrained: bool = False
                         ) -> float:
        """The start mixture's share lam for the trial after ``records`` (0: none)."""
        lam = self.mixture_share(constrained)
        if not lam:
            return 0.0
        first, _ = trials_to_success(records)
        k = records[-1].trial + 1 if records else 0
        on = {"always": True, "solved": first is not None,
              "last": first is not None and (
                  k >= self.trials or (self.stop_after_success is not None
                                       and k >= first + self.stop_after_success))}
        return lam if on[self.start_mixture_when] else 0.0

    def search_budget(self, trial: int) -> int:
        """Line searches of trial ``trial``'s policy search (1-based; budget_ramp)."""
        if self.budget_ramp is None or trial >= self.budget_ramp:
            return self.max_iter
        return max(1, math.ceil(self.max_iter * trial / self.budget_ramp))

    def stall(self) -> tuple[int, float] | None:
        """The search's progress rule for optimize_policy, or None."""
        return None if self.stall_window is None else (self.stall_window, self.stall_tol)

    def gp_settings(self, n: int, n_inducing: int) -> GPTrainSettings:
        """GP training settings of a trial on ``n`` points: the iteration cap of the model
        kind (full GP, or FITC once n > n_inducing, ramped by ``fitc_ramp``) and the
        progress rule."""
        cap = self.gp_max_iter
        if n > n_inducing:
            cap = self.fitc_max_iter
            if self.fitc_ramp:
                cap = min(cap, math.ceil(cap * (n - n_inducing) / n_inducing))
        return GPTrainSettings(max_iter=cap, stop_window=self.gp_stop_window,
                               stop_rtol=self.gp_stop_rtol)

    def success_rule(self) -> SuccessRule:
        return SuccessRule(self.success_threshold, self.success_hold)

    def finished(self, records: Sequence[TrialRecord]) -> bool:
        """Whether a run with these records is over: all trials done, or the
        ``stop_after_success`` trials after the first success are done."""
        if records and records[-1].trial >= self.trials:
            return True
        first, _ = trials_to_success(records)
        return (self.stop_after_success is not None and first is not None
                and records[-1].trial >= first + self.stop_after_success)

    @property
    def alpha_auto(self) -> bool:
        """Whether the weight is set at each trial (learning/auto_alpha.py)."""
        return self.alpha == "auto"

    def alpha_0(self, default_alpha: float | None) -> float:
        """The exploration weight alpha_0: 0 for PILCO, else ``alpha`` or the problem's
        ``default_alpha``; ValueError if AEPILCO has neither; NaN for 'auto' (no fixed
        weight)."""
        if self.method == "pilco":
            return 0.0
        if self.alpha_auto:
            return math.nan
        if self.alpha is not None:
            return float(self.alpha)
        if default_alpha is None:
            raise ValueError("method 'aepilco' needs an exploration weight: this system has no "
                             "default_alpha, so give alpha (aepilco run ... --alpha A)")
        return float(default_alpha)

    def alpha_at(self, trial: int, default_alpha: float | None) -> float:
        """Exploration weight used in trial ``trial`` (1-based), paper Eq. 20 if decaying."""
        a0 = self.alpha_0(default_alpha)
        if self.method == "pilco" or self.alpha_decay is None:
            return a0
        return a0 * math.exp(-self.alpha_decay * trial)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> LearnerConfig:
        """Inverse of to_dict for a saved config: renamed settings (RENAMED) are read under
        their new names, settings added later take their defaults (or, for those whose
        default changed since, ABSENT's value, which they had then), and keys this version
        does not know (such as the system, stored beside the config now) are ignored."""
        d = {**ABSENT, **{RENAMED.get(k, k): v for k, v in d.items()}}
        d = {k: RENAMED_VALUES.get(k, {}).get(v, v) if isinstance(v, str) else v
             for k, v in d.items()}
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})
