"""The result of a verification: named checks with limits, and the report that lists them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

__all__ = ["B2B_LIMITS", "SIL_LIMITS", "Check", "VerificationReport"]

B2B_LIMITS = {"double": 1e-12, "float": 1e-5}
"""Largest allowed back-to-back difference of ``s``, the next state and the reset state,
relative to ``max(1, |value|)``; the voltages' limit is derived from the law's rounding
(:func:`omni_toolbox.codegen.backtoback.voltage_rounding_bound`)."""
SIL_LIMITS = {"double": 1e-9, "float": 1e-5}
"""Largest allowed difference of the SIL position error from the all-Python run, m."""


@dataclass(frozen=True)
class Check:
    """One verified quantity: ``value`` must be ``<= limit`` (``limit`` None: information)."""

    name: str
    value: float
    limit: float | None
    unit: str = ""

    @property
    def passed(self) -> bool:
        """``value <= limit`` (always True for information rows); NaN fails."""
        return self.limit is None or (math.isfinite(self.value) and self.value <= self.limit)

    def line(self) -> str:
        """One line of the report."""
        if self.limit is None:
            return f"  info  {self.name:<58} {self.value:.3g} {self.unit}".rstrip()
        status = "ok  " if self.passed else "FAIL"
        return (
            f"  {status}  {self.name:<58} {self.value:.3e} <= {self.limit:.0e} {self.unit}".rstrip()
        )


@dataclass(frozen=True)
class VerificationReport:
    """The checks of one export, in order."""

    api: str
    real: str
    directory: Path
    checks: tuple[Check, ...]
    scratch: bool = False
    """``directory`` was a temporary export, removed after the checks: not printed."""

    @property
    def passed(self) -> bool:
        """Every check passed."""
        return all(c.passed for c in self.checks)

    def value(self, name: str) -> float:
        """The value of the check called ``name``."""
        return next(c.value for c in self.checks if c.name == name)

    def format(self) -> str:
        """A short human-readable report."""
        where = "a scratch export with the same inputs" if self.scratch else self.directory
        head = f"verification of {self.api} ({self.real}) in {where}:"
        tail = "PASSED" if self.passed else "FAILED"
        return "\n".join([head, *(c.line() for c in self.checks), f"  => {tail}"])
