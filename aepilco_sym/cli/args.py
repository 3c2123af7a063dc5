"""argparse types that turn bad text into a message naming the option (exit code 2)."""

from __future__ import annotations

import argparse
import math


def finite(name: str):
    """Type: a finite float."""
    def parse(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number, got {text!r}")
        return v
    return parse


def int_at_least(name: str, lo: int = 1):
    """Type: an integer >= lo."""
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"{name} must be >= {lo}, got {v}")
        return v
    return parse


def unit_open(name: str):
    """Type: a number in (0, 1)."""
    def parse(text):
        v = finite(name)(text)
        if not 0 < v < 1:
            raise argparse.ArgumentTypeError(f"{name} must be in (0, 1), got {text!r}")
        return v
    return parse


def at_least_zero(name: str):
    """Type: a finite number >= 0."""
    def parse(text):
        v = finite(name)(text)
        if v < 0:
            raise argparse.ArgumentTypeError(f"{name} must be >= 0, got {text!r}")
        return v
    return parse


def constraint_spec(text: str):
    """Type of --constraint: STATE:LO:HI (STATE a state name or an index of the ODE state)
    -> (state, lo, hi); whether STATE exists is checked against the system later."""
    parts = text.split(":")
    if len(parts) != 3 or not parts[0]:
        raise argparse.ArgumentTypeError(f"--constraint must be STATE:LO:HI (e.g. x:-0.2:0.2), "
                                         f"got {text!r}")
    state = int(parts[0]) if parts[0].isdigit() else parts[0]
    lo, hi = (finite(f"--constraint {text!r}: {which}")(v)
              for which, v in (("LO", parts[1]), ("HI", parts[2])))
    if not lo < hi:
        raise argparse.ArgumentTypeError(f"--constraint {text!r}: LO must be below HI, got "
                                         f"LO = {lo:g}, HI = {hi:g}")
    return (state, lo, hi)


def risk(text: str) -> float:
    """Type of --risk: a number in (0, 0.5)."""
    v = finite("--risk")(text)
    if not 0 < v < 0.5:
        raise argparse.ArgumentTypeError(f"--risk must be in (0, 0.5) (the per-step "
                                         f"probability of leaving the bounds), got {text!r}")
    return v


def share(text: str) -> float:
    """Type of --start-mixture: 0 (off) or a number in (0, 1)."""
    v = finite("--start-mixture")(text)
    if not 0 <= v < 1:
        raise argparse.ArgumentTypeError(f"--start-mixture must be 0 (off) or in (0, 1) (the "
                                         f"share of the start variance in the components' "
                                         f"spread), got {text!r}")
    return v
