"""The error of a fixed-point law against the double law on random inputs of its range.

:func:`measure` runs the bit-accurate model (:mod:`.model`, equal to the C bit for bit)
and the double CasADi law of :mod:`omni_toolbox.laws` (the baked one, or the
parametric one with each row's parameters) on the same random inputs
(:mod:`.inputs`) and returns the largest voltage and ``s`` differences, and the largest
change of the voltages that the error of the next state causes to first order,
``|dV/dx (x_next_fixed - x_next_double)|`` (the integral and anti-windup arithmetic,
which the voltages of the same sample do not show). The export
measures every law it writes (:func:`~.export.export_fixed`): the figure is measured,
not proven (the largest errors sit in thin corners of the box, so more inputs can find
a larger one), and is stated as such in the header.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from omni_toolbox import laws
from omni_toolbox.codegen.fixed.inputs import operating_inputs, parameter_rows
from omni_toolbox.codegen.fixed.law import FixedLaw
from omni_toolbox.codegen.fixed.model import Events
from omni_toolbox.conventions import AXES
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

if TYPE_CHECKING:
    import casadi

__all__ = ["SAMPLES", "VOLTAGE_TARGET", "Accuracy", "measure"]

VOLTAGE_TARGET = 5e-3
"""Largest ``|V_fixed - V_double|`` aimed at, V: below one step of a 12-bit PWM at 24 V."""

SAMPLES = 50_000
"""Inputs an export is measured on: the largest errors sit in thin corners of the box, and
fewer inputs miss some (20,000 put the weak-motor robot of the sweep 2x too low)."""

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Accuracy:
    """What :func:`measure` found.

    Attributes
    ----------
    voltage : float
        ``max |V_fixed - V_double|``, V.
    state_voltage : float
        ``max |dV/dx (x_next_fixed - x_next_double)|``, V: what the state's error does to
        the voltages (first order, at the same inputs).
    s_over_phi : float or None
        ``max |s_fixed - s_double| / Phi`` (ISMC), else None.
    samples, seed : int
        The inputs it was measured on.
    model : tuple of int arrays
        The model's ``(status, voltage, s, x_next)`` on those inputs.
    events : Events
        The model's counts over them.
    """

    voltage: float
    state_voltage: float
    s_over_phi: float | None
    samples: int
    seed: int
    model: tuple[IntArray, IntArray, IntArray, IntArray]
    events: Events

    @property
    def worst(self) -> float:
        """The larger of ``voltage`` and ``state_voltage``, V."""
        return max(self.voltage, self.state_voltage)

    @property
    def meets_target(self) -> bool:
        """``worst <= VOLTAGE_TARGET``."""
        return self.worst <= VOLTAGE_TARGET

    def line(self) -> str:
        """One line: the figures and what they were measured on."""
        s = "" if self.s_over_phi is None else f", max |ds|/Phi {self.s_over_phi:.1e}"
        return (
            f"max |dV| {self.voltage * 1e3:.2f} mV (state error: {self.state_voltage * 1e3:.2f}"
            f" mV){s} against the double law over {self.samples:,} random inputs of the"
            f" range (seed {self.seed})"
        )


def _p(p_si: npt.NDArray[np.float64] | None) -> tuple[npt.NDArray[np.float64], ...]:
    return () if p_si is None else (p_si.T,)


def _state_effect(law: FixedLaw, robot: RobotParams, gains: Gains) -> casadi.Function:
    """``(x, pose, velocity, ref[, p], dx) -> dV/dx dx`` of the double law."""
    import casadi as ca

    if law.parameters is None:
        function = laws.law_function(law.kind, robot, gains)
    else:
        function = laws.parametric_law_function(law.kind, robot.wheel_angles)
    n_in = 4 if law.parameters is None else 5
    symbols = [ca.SX.sym(f"in{i}", function.size1_in(i)) for i in range(n_in)]
    dx = ca.SX.sym("dx", function.size1_in(0))
    voltage = function.call(symbols)[0]
    return ca.Function("state_effect", [*symbols, dx], [ca.jtimes(voltage, symbols[0], dx)])


def measure(
    law: FixedLaw, robot: RobotParams, gains: Gains, *, samples: int = SAMPLES, seed: int = 0
) -> Accuracy:
    """The accuracy of ``law`` (module docstring); ``robot`` and ``gains`` are the baked ones
    (with run-time parameters, the wheel layout and the design values)."""
    ints, real = operating_inputs(law, gains.column("kd"), samples, seed)
    p_int, p_si = (None, None) if law.parameters is None else parameter_rows(law, samples, seed)
    events = Events()
    model = law.evaluate_step(*ints, p_int, events=events)
    if p_si is None:
        out = laws.law_function(law.kind, robot, gains)(*(a.T for a in real))
        phi = np.asarray(gains.column("phi"))
    else:
        function = laws.parametric_law_function(law.kind, robot.wheel_angles)
        out = function(*(a.T for a in real), p_si.T)
        phi = p_si[:, [laws.LAW_PARAMETERS.index(f"phi_{a}") for a in AXES]]
    valid = model[0] == 0
    dv = np.abs(model[1] / 2.0**law.voltage_frac - np.asarray(out[0]).T)[valid]
    # The accumulators saturate at their bound by design (omni_toolbox.codegen.fixed.law).
    x_next = np.asarray(out[2]).T.copy()
    bounds = np.asarray(law.integral_bounds)
    x_next[:, : len(bounds)] = np.clip(x_next[:, : len(bounds)], -bounds, bounds)
    dx = model[3] / 2.0 ** np.asarray(law.state_fracs) - x_next
    effect = _state_effect(law, robot, gains)(*(a.T for a in real), *_p(p_si), dx.T)
    state = np.abs(np.asarray(effect).T)[valid]
    s_over_phi = None
    if law.kind == "ismc":
        s = np.asarray(out[1]).T
        ds = np.abs(model[2] / 2.0 ** np.asarray(law.s_fracs) - s) / phi
        s_over_phi = float(np.max(ds[valid], initial=0.0))
    return Accuracy(
        voltage=float(np.max(dv, initial=0.0)),
        state_voltage=float(np.max(state, initial=0.0)),
        s_over_phi=s_over_phi,
        samples=samples,
        seed=seed,
        model=model,
        events=events,
    )
