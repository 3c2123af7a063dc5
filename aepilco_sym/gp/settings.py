"""Settings of GP hyperparameter training (full GP and FITC): one frozen dataclass."""

from __future__ import annotations

from dataclasses import dataclass

from ..util.validate import finite_scalar, integer


@dataclass(frozen=True)
class GPTrainSettings:
    """Settings of GP hyperparameter training."""

    noise_floor: float = 1e-3
    """Minimum noise standard deviation sn. Enforced as the hard lower bound
    log sn >= log(noise_floor) of the L-BFGS-B box (so sn^2 >= noise_floor^2 also acts as the
    jitter of the full-GP Cholesky). A warm start below the floor is clipped onto it."""

    ls_ratio: float = 100.0
    """Length-scale curb: log ell_d is kept within about +-log(ls_ratio) of log std_d(X) by the
    penalty ((log ell_d - log std_d) / log(ls_ratio))^penalty_power. Must be > 1."""

    snr_max: float = 500.0
    """Signal-to-noise curb: sf / sn is kept below about snr_max by the penalty
    ((log sf - log sn) / log(snr_max))^penalty_power. Must be > 1."""

    penalty_power: int = 30
    """Even exponent p >= 2 of both curb penalties (high: flat inside, steep wall outside)."""

    max_iter: int = 300
    """Maximum number of L-BFGS-B iterations per optimisation run (per output for the full GP,
    for the joint problem for FITC)."""

    stop_window: int | None = None
    """Progress rule: end an optimisation run once this many L-BFGS-B iterations lowered the
    objective by less than ``stop_rtol`` * max(|objective|, 1); None = run to ``max_iter``."""

    stop_rtol: float = 1e-4
    """Relative decrease over ``stop_window`` iterations that counts as progress."""

    restarts: int = 0
    """Number of extra full-GP optimisation runs per output from random perturbations of the
    start (N(0, restart_scale^2) added to every log-hyperparameter); the best run wins. Not used
    by FITC training."""

    restart_scale: float = 0.5
    """Standard deviation of the log-space perturbation used for restarts."""

    fitc_jitter: float = 1e-6
    """FITC: jitter added to Kuu, relative to the signal variance: Kuu + fitc_jitter * sf^2 I.
    The same Kuu is used in training, in ``precompute_fitc`` and hence in prediction."""

    fitc_init_subset: int = 256
    """FITC without a warm start hyp0: hyperparameters are first fitted by ``train_full``
    on a random subset of at most this many training points, then optimised jointly with the
    inducing inputs on the FITC objective."""

    def progress(self) -> tuple[int, float] | None:
        """(stop_window, stop_rtol) for curbs.run_lbfgsb, or None."""
        return None if self.stop_window is None else (self.stop_window, self.stop_rtol)

    def __post_init__(self) -> None:
        for name in ("noise_floor", "ls_ratio", "snr_max", "restart_scale", "fitc_jitter"):
            finite_scalar(getattr(self, name), f"GPTrainSettings.{name}")
        for name, ok, why in (("noise_floor", self.noise_floor > 0, "> 0"),
                              ("ls_ratio", self.ls_ratio > 1, "> 1"),
                              ("snr_max", self.snr_max > 1, "> 1"),
                              ("restart_scale", self.restart_scale > 0, "> 0"),
                              ("fitc_jitter", self.fitc_jitter >= 0, ">= 0")):
            if not ok:
                raise ValueError(f"GPTrainSettings.{name} must be {why}, "
                                 f"got {getattr(self, name)!r}")
        for name, lo in (("penalty_power", 2), ("max_iter", 1), ("restarts", 0),
                         ("fitc_init_subset", 1)):
            integer(getattr(self, name), f"GPTrainSettings.{name}", lo)
        if self.stop_window is not None:
            integer(self.stop_window, "GPTrainSettings.stop_window")
        if not finite_scalar(self.stop_rtol, "GPTrainSettings.stop_rtol") >= 0:
            raise ValueError(f"GPTrainSettings.stop_rtol must be >= 0, got {self.stop_rtol}")
        if self.penalty_power % 2 != 0:
            raise ValueError(f"GPTrainSettings.penalty_power must be even, "
                             f"got {self.penalty_power}")


def check_settings(settings) -> GPTrainSettings:
    """``settings`` or the defaults; ValueError for anything that is not a GPTrainSettings."""
    if settings is None:
        return GPTrainSettings()
    if not isinstance(settings, GPTrainSettings):
        raise ValueError(f"settings must be a GPTrainSettings, got {type(settings).__name__}")
    return settings
