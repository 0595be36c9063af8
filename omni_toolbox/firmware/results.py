"""The figures of a processor-in-the-loop run: :class:`TargetResult`, :class:`PilReport`."""

from __future__ import annotations

import math
from dataclasses import dataclass

from omni_toolbox.firmware.targets import Target

__all__ = ["PIL_LIMITS", "S_FLOOR", "PilReport", "TargetResult"]

PIL_LIMITS: dict[str, dict[str, float]] = {
    "float": {"voltage": 1e-4, "s": 1e-5, "loop": 1e-5},
    "double": {"voltage": 1e-9, "s": 1e-9, "loop": 1e-9},
}
"""Largest allowed target-host differences: voltage (V), ``s`` and state (relative), loop (m)."""

S_FLOOR = 1e-3
"""``s`` and state differences are relative to ``max(|host value|, S_FLOOR)``."""


@dataclass(frozen=True)
class TargetResult:
    """The PIL figures of one export on one target.

    Attributes
    ----------
    target : Target
    real : {"float", "double"}
    instructions_per_step : float
        Executed instructions per ``<api>_step`` call, the call included (exact
        count, mean over the count build's inputs).
    text_bytes, data_bytes, bss_bytes : int
        ``arm-none-eabi-size`` of the controller object (text includes read-only data).
    stack_bytes : int
        Deepest stack of ``<api>_step`` by ``-fstack-usage`` over the object's call graph.
    stack_bytes_measured : int
        Deepest stack of the step on the target (painted stack; libm included).
    linked_bytes : int
        Flash the controller object (reset and step) takes in the linked PIL image
        (unused sections dropped by ``--gc-sections``; from the linker map).
    libm_bytes : int
        Flash newlib's libm adds for the controller (the linker map).
    max_voltage_difference : float
        Back to back, ``max |U_target - U_host|``, V.
    max_s_relative_difference, max_state_relative_difference : float
        Back to back, ``max |a - b| / max(|b|, S_FLOOR)`` for ``s`` and the next state.
    status_mismatches : int
        Back-to-back samples whose status codes differ.
    closed_loop_max_difference_m, closed_loop_final_difference_m : float
        Largest and final ``|e_target - e_host|`` of the position error over the
        scenarios, m.
    samples : int
        Back-to-back inputs in the operating range.
    fault_samples : int
        Back-to-back inputs with a non-finite entry (0 when the step returns no status).
    """

    target: Target
    real: str
    instructions_per_step: float
    text_bytes: int
    data_bytes: int
    bss_bytes: int
    stack_bytes: int
    stack_bytes_measured: int
    linked_bytes: int
    libm_bytes: int
    max_voltage_difference: float
    max_s_relative_difference: float
    max_state_relative_difference: float
    status_mismatches: int
    closed_loop_max_difference_m: float
    closed_loop_final_difference_m: float
    samples: int
    fault_samples: int = 0

    @property
    def passed(self) -> bool:
        """Every difference within :data:`PIL_LIMITS` (NaN fails) and equal statuses."""
        limits = PIL_LIMITS[self.real]
        pairs = (
            (self.max_voltage_difference, limits["voltage"]),
            (self.max_s_relative_difference, limits["s"]),
            (self.max_state_relative_difference, limits["s"]),
            (self.closed_loop_max_difference_m, limits["loop"]),
            (self.closed_loop_final_difference_m, limits["loop"]),
        )
        return self.status_mismatches == 0 and all(
            math.isfinite(v) and v <= limit for v, limit in pairs
        )

    def to_dict(self) -> dict[str, object]:
        """The JSON record of this target."""
        return {
            "target": self.target.name,
            "board": self.target.board,
            "real": self.real,
            "instructions_per_step": self.instructions_per_step,
            "text_bytes": self.text_bytes,
            "data_bytes": self.data_bytes,
            "bss_bytes": self.bss_bytes,
            "stack_bytes": self.stack_bytes,
            "stack_bytes_measured": self.stack_bytes_measured,
            "linked_bytes": self.linked_bytes,
            "libm_bytes": self.libm_bytes,
            "max_voltage_difference": self.max_voltage_difference,
            "max_s_relative_difference": self.max_s_relative_difference,
            "max_state_relative_difference": self.max_state_relative_difference,
            "status_mismatches": self.status_mismatches,
            "closed_loop_max_difference_m": self.closed_loop_max_difference_m,
            "closed_loop_final_difference_m": self.closed_loop_final_difference_m,
            "samples": self.samples,
            "fault_samples": self.fault_samples,
            "passed": self.passed,
        }


@dataclass(frozen=True)
class PilReport:
    """The PIL results of one export, one row per target."""

    api: str
    real: str
    optimization: str
    results: tuple[TargetResult, ...]

    @property
    def passed(self) -> bool:
        """Every target passed."""
        return all(r.passed for r in self.results)

    def to_dict(self) -> dict[str, object]:
        """The JSON form: ``{"api", "real", "optimization", "limits", "passed", "targets"}``."""
        return {
            "api": self.api,
            "real": self.real,
            "optimization": self.optimization,
            "limits": dict(PIL_LIMITS[self.real]),
            "passed": self.passed,
            "targets": [r.to_dict() for r in self.results],
        }

    def format(self) -> str:
        """The table: one row per target, the limits in the title, the units below."""
        limits = PIL_LIMITS[self.real]
        head = (
            f"processor in the loop: {self.api} ({self.real}, arm-none-eabi-gcc"
            f" {self.optimization}) against the host build; limits |dV| <= {limits['voltage']:.0e}"
            f" V, s {limits['s']:.0e} rel., loop {limits['loop']:.0e} m"
        )
        columns = (
            f"  {'target':<11} {'board':<11} {'instr/step':>10} {'text/data/bss':>13}"
            f" {'stack':>9} {'linked':>6} {'libm':>5} {'max |dV|':>8} {'s rel.':>7} {'loop max':>8}"
            f" {'loop end':>8}  result"
        )
        rows = [
            f"  {r.target.name:<11} {r.target.board:<11} {r.instructions_per_step:>10.1f}"
            f" {f'{r.text_bytes}/{r.data_bytes}/{r.bss_bytes}':>13}"
            f" {f'{r.stack_bytes}/{r.stack_bytes_measured}':>9} {r.linked_bytes:>6}"
            f" {r.libm_bytes:>5}"
            f" {r.max_voltage_difference:>8.1e} {r.max_s_relative_difference:>7.0e}"
            f" {r.closed_loop_max_difference_m:>8.1e} {r.closed_loop_final_difference_m:>8.1e}"
            f"  {'ok' if r.passed else 'FAIL'}"
            for r in self.results
        ]
        units = [
            "  bytes: text/data/bss of the controller object; stack: -fstack-usage/painted on",
            "  the target (libm included when it runs); linked: the controller's flash in the",
            "  image; libm: flash newlib's libm adds. |dV| in V, loop in m.",
        ]
        tail = "  => " + ("PASSED" if self.passed else "FAILED")
        return "\n".join([head, columns, *rows, *units, tail])
