"""Per-system settings of the reproduction, each number with where it came from.

"paper" = aepilco-paper.md section 4; "spec" = scenarios.md (the original package's
reference settings); "ours" = a choice of this project, said why.
"""

from __future__ import annotations

from dataclasses import dataclass

from aepilco_sym.learning import LearnerConfig
from aepilco_sym.problems import PROBLEMS


@dataclass(frozen=True)
class SystemSetup:
    name: str
    n_centres: int  # paper 4.1: "basic functions ... 100, 150, 100 and 200"
    line_searches: int  # paper 4.1: "policy searches ... 12, 30, 20 and 30"

    omega: float  # paper Eq. 20 text: "omega ... 0.2, 500, 100 and 1000", alpha0 = 0.1
    trials: int  # spec: "trials in the reference run" 15 / 40 / 20 / 40
    tail_steps: int  # paper Fig. 3: mean cost of the final 16 / 30 / 20 / 70 steps
    paper_trials: dict  # paper Table 7
    paper_distance: dict  # paper Table 6
    paper_time: dict  # paper Table 8 (total, per trial; seconds)
    # ours: end a run this many trials after its first success (None = all trials). Trials
    # after that cannot change trials-to-success, and on 2 cores the 40-trial systems cost
    # tens of minutes per run; 3 more trials still show whether the solution holds.
    stop_after_success: int | None = 3

    @property
    def alpha_fixed(self) -> float:
        """paper 4.3 / Fig. 3: the alpha that worked best, kept with the system
        (Problem.default_alpha)."""
        return PROBLEMS[self.name].default_alpha


ALPHA0 = 0.1  # paper Eq. 20 text
REFERENCE_LINE_SEARCHES = 150  # spec: the reference capped BFGS at 150 line searches

SYSTEMS = {
    "cartpole": SystemSetup("cartpole", 100, 12, 0.2, 15, 16,
                            {"pilco": 8, "aepilco-fixed": 7, "aepilco-decay": 4},
                            {"pilco": 0.3874, "aepilco": 0.1013},
                            {"pilco": (27, 3.4), "aepilco": (18, 4.5)},
                            stop_after_success=None),  # cheap: full learning curves
    "pendubot": SystemSetup("pendubot", 150, 30, 500.0, 40, 30,
                            {"pilco": 15, "aepilco-fixed": 10, "aepilco-decay": 9},
                            {"pilco": 0.3433, "aepilco": 0.0635},
                            {"pilco": (56, 3.7), "aepilco": (41, 4.6)}),
    "double_pendulum": SystemSetup("double_pendulum", 100, 20, 100.0, 20, 20,
                                   {"pilco": 10, "aepilco-fixed": 6, "aepilco-decay": 5},
                                   {"pilco": 1.7250, "aepilco": 0.0787},
                                   {"pilco": (38, 3.8), "aepilco": (23, 4.6)}),
    "cart_double_pendulum": SystemSetup("cart_double_pendulum", 200, 30, 1000.0, 40,
                                        70, {"pilco": 34, "aepilco-fixed": 26,
                                             "aepilco-decay": 24},
                                        {"pilco": 1.9974, "aepilco": 0.2946},
                                        {"pilco": (134, 3.9), "aepilco": (112, 4.7)}),
}

#: method name -> (learner method, alpha schedule, literal sign of Eq. 12, exploration term).
#: The paper's methods use its term and its alphas; the scale-free terms (objective/terms.py,
#: ours) run with alpha 'auto' or, as a sweep, a fixed alpha given as NAME@ALPHA (there is
#: no paper value for them).
METHODS = {
    "pilco": ("pilco", None, False, "paper"),
    "aepilco-fixed": ("aepilco", "fixed", False, "paper"),
    "aepilco-fixed-literal": ("aepilco", "fixed", True, "paper"),
    "aepilco-decay": ("aepilco", "decay", False, "paper"),
    "aepilco-decay-literal": ("aepilco", "decay", True, "paper"),
    "aepilco-info-auto": ("aepilco", "auto", False, "info-gain"),
    "aepilco-norm-auto": ("aepilco", "auto", False, "normalised"),
    "aepilco-info": ("aepilco", "fixed", False, "info-gain"),
    "aepilco-norm": ("aepilco", "fixed", False, "normalised"),
}
#: methods that exist only with an @ALPHA (no default weight)
NEEDS_ALPHA = ("aepilco-info", "aepilco-norm")

#: paper: the paper's line-search budgets; reference: the original package's 150;
#: paper-gpstop: the paper's budgets with GP training's progress rule (GP_STOP), the
#: speed issue's candidate, compared on paired seeds against `paper` before it is adopted.
#: reference-ramp: the reference's 150 reached over the first BUDGET_RAMP trials
#: (LearnerConfig.budget_ramp), compared on paired seeds against both.
#: reference-noisy: the reference with the policy predicted on noisy observations
#: (LearnerConfig.noisy_input), compared on paired seeds against `reference`.
#: reference-stuck: reference-noisy with the stuck rule (LearnerConfig.stuck_trials), the
#: learner's default; every other variant runs without the rule, as its grids did.
#: reference-explore: reference-stuck whose stuck trials explore instead of starting afresh
#: (LearnerConfig.stuck_explore = STUCK_EXPLORE); reference-explore-once explores only in
#: the stuck trials (stuck_explore_once).
#: reference-gpramp: reference-stuck with FITC's iterations ramped in after the switch
#: (LearnerConfig.fitc_ramp), the speed issue's no-jump candidate, paired against
#: reference-stuck runs started from its own trials before the switch (paper_repro/NOTES.md).
#: reference-mixture: reference-gpramp with the start mixture of the handed-over search
#: (MIXTURE, in the last trial): the learner's defaults of 2026-12-21, paired against
#: reference-gpramp for the final policies' share of start states.
#: reference-gpramp-explore-once: reference-explore-once with FITC's iterations ramped in,
#: paired against reference-gpramp runs it starts from at their first stuck trial
#: (`python -m paper_repro.pair_prefix ... --at stuck`).
#: (in the order the report writes their sections)
VARIANTS = ("reference", "paper", "paper-gpstop", "reference-ramp", "reference-noisy",
            "reference-stuck", "reference-explore", "reference-explore-once",
            "reference-gpramp", "reference-mixture", "reference-gpramp-explore-once")
#: the variants with FITC's iterations ramped in -> the variant whose other settings they have
GPRAMP = {"reference-gpramp": "reference-stuck", "reference-mixture": "reference-stuck",
          "reference-gpramp-explore-once": "reference-explore-once"}
#: ours: trial 1 searches ceil(150 / 8) = 19 line searches (about the paper's 20 on the
#: double pendulum), trial k 19 k, the whole 150 from trial 8 on
BUDGET_RAMP = 8
#: (window, relative tolerance) of GP training's progress rule in variant paper-gpstop
#: (bench/results/gp-training: 10.8x faster warm FITC refits at N = 2400 on the pendubot).
GP_STOP = (5, 1e-3)
#: the stuck rule's window in variant reference-stuck (LearnerConfig's default)
STUCK_TRIALS = 3
#: the information-gain term's fraction in variant reference-explore (auto_alpha's default)
STUCK_EXPLORE = 0.1
#: (share, when) of the start mixture in variant reference-mixture: LearnerConfig's defaults
#: of 2026-12-21 (DEFAULT_MIXTURE, 'last'), pinned so a later default does not move the grid
MIXTURE = (0.5, "last")
#: the variants with the noisy-observation prediction; from the second on with the stuck
#: rule, from the third on exploring when stuck
NOISY = ("reference-noisy", "reference-stuck", "reference-explore", "reference-explore-once")

#: paper 4.3 / Fig. 3: the fixed alphas compared per system (besides 0 = PILCO)
FIG3_ALPHAS = {"cartpole": (0.1, 0.2, 0.3, 0.4), "pendubot": (0.002, 0.004, 0.005, 0.006),
               "double_pendulum": (0.0005, 0.001, 0.0015, 0.002),
               "cart_double_pendulum": (0.0001, 0.0002, 0.0005, 0.001)}


def sweep_method(alpha: float, literal: bool = False) -> str:
    """Name of a fixed-alpha run at a chosen alpha, e.g. 'aepilco-fixed@0.1'."""
    return f"aepilco-fixed{'-literal' if literal else ''}@{alpha:g}"


def fig3_methods(system: str) -> list[str]:
    """The Figure 3 sweep of ``system`` other than the runs of METHODS (alpha 0 and the
    paper's chosen alpha)."""
    return [sweep_method(a) for a in FIG3_ALPHAS[system] if a != SYSTEMS[system].alpha_fixed]


def parse_method(method: str) -> tuple[str, float | None]:
    """'aepilco-fixed@0.1' -> ('aepilco-fixed', 0.1); a METHODS name -> (name, None)."""
    base, at, text = str(method).partition("@")
    if base not in METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)} "
                         "(fixed-alpha ones may take @alpha, e.g. aepilco-fixed@0.1)")
    if not at:
        if base in NEEDS_ALPHA:
            raise ValueError(f"{base!r} needs a weight: {base}@ALPHA (e.g. {base}@0.1)")
        return base, None
    if METHODS[base][1] != "fixed":
        raise ValueError(f"only fixed-alpha methods take @alpha, got {method!r}")
    try:
        alpha = float(text)
    except ValueError:
        alpha = float("nan")
    if not (alpha > 0 and alpha < float("inf")):
        raise ValueError(f"alpha in {method!r} must be a positive finite number")
    return base, alpha


def make_config(system: str, method: str, seed: int, *, variant: str = "paper",
                quick: bool = False) -> LearnerConfig:
    """The LearnerConfig of one run of ``system`` (``method``: a METHODS name or a sweep
    name such as 'aepilco-fixed@0.1'). ``reference`` uses 150 line searches (the original
    package's budget), ``reference-ramp`` reaches it over the first BUDGET_RAMP trials;
    ``quick`` shrinks everything for a minutes-long smoke run."""
    if system not in SYSTEMS:
        raise ValueError(f"unknown system {system!r}; known: {', '.join(SYSTEMS)}")
    base, alpha_given = parse_method(method)
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    s = SYSTEMS[system]
    learner_method, schedule, literal, exploration = METHODS[base]
    alpha = {None: None, "fixed": s.alpha_fixed, "decay": ALPHA0, "auto": "auto"}[schedule]
    if alpha_given is not None:
        alpha = alpha_given
    decay = s.omega if schedule == "decay" else None
    reference = variant.startswith("reference")
    iters = REFERENCE_LINE_SEARCHES if reference else s.line_searches
    trials, centres = s.trials, s.n_centres
    if quick:  # ours: small enough for the test suite and a few-minute smoke run
        trials, centres, iters = 2, 10, 3
    # the search by name, so the reproduction does not follow a later change of the
    # learner's default: "bfgs-wp", the one every committed grid ran with
    gp_stop = GP_STOP if variant == "paper-gpstop" else (None, 1e-3)
    mixture = (MIXTURE if variant == "reference-mixture"
               else (0.0, "solved"))  # 'solved': what the committed folders recorded
    ramp = variant in GPRAMP
    variant = GPRAMP.get(variant, variant)  # otherwise that variant's settings
    return LearnerConfig(optimizer="bfgs-wp", method=learner_method, alpha=alpha,
                         alpha_decay=decay, literal_sign=literal, exploration=exploration,
                         trials=trials, seed=seed,
                         max_iter=iters,
                         budget_ramp=BUDGET_RAMP if variant == "reference-ramp" else None,
                         n_centres=centres, fitc_max_iter=10 if quick else 100,
                         gp_max_iter=30 if quick else 300,
                         gp_stop_window=gp_stop[0], gp_stop_rtol=gp_stop[1],
                         fitc_ramp=ramp,
                         stop_after_success=None if quick else s.stop_after_success,
                         noisy_input=variant in NOISY,
                         stuck_trials=STUCK_TRIALS if variant in NOISY[1:] else None,
                         stuck_explore=STUCK_EXPLORE if variant in NOISY[2:] else None,
                         stuck_explore_once=variant == "reference-explore-once",
                         # no grid before reference-mixture ran with the start mixture (the
                         # learner's default since 2026-12-21)
                         start_mixture=mixture[0], start_mixture_when=mixture[1],
                         # IPOPT's polish (2026-12-21) needs constraints, which no grid has;
                         # pinned as the committed folders read
                         feasible_polish=False,
                         # the MC check's J guard (2026-12-21) is off where no check runs
                         mc_margin=None)
