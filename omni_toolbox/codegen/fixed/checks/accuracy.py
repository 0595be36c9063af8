"""The error of a fixed-point law against the double law on random inputs of its range.

:func:`measure` runs the bit-accurate model (:mod:`.model`, equal to the C bit for bit)
and the double CasADi law of :mod:`omni_toolbox.laws` (the baked one, or the parametric
one with each row's parameters) on the same random inputs (:mod:`.inputs`) and returns
the largest voltage and ``s`` differences, and the largest change of the voltages
(before the clamp) that the error of the next state causes to first order,
``|dV/dx (x_next_fixed - x_next_double)|`` (the integral and anti-windup arithmetic,
which the voltages of the same sample do not show), after one sample and under
held inputs (:data:`HELD_STEPS` samples here; an export replaces it by the drift over the
declared duration, :func:`.hold.measure_hold`, 10 s by default), and the largest voltage
difference over
:data:`SEQUENCE_ROWS` random sequences of :data:`SEQUENCE_STEPS` samples (fresh random
inputs of the range each sample, the state carried from sample to sample in both laws: the
state errors accumulate, which one sample does not show; the fast lowering of the PID with
run-time parameters measured 0.25 mV per sample but 10.6 mV over 30). The export measures
every law it writes (:func:`~.export.export_fixed`): the figures are measured, not proven
(the largest errors sit in thin corners of the box, so more inputs can find a larger one),
and are stated as such in the header.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from omni_toolbox import controllers, laws
from omni_toolbox.codegen.fixed.checks.inputs import operating_inputs, parameter_rows
from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
from omni_toolbox.codegen.fixed.lowering.model import Events
from omni_toolbox.conventions import AXES
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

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
        ``max |dV/dx (x_next_fixed - x_next_double)|``, V, with ``V`` the voltages before
        the clamp: what the state's error does to them once a wheel leaves the clamp
        (first order, at the same inputs).
    sequence_voltage : float
        ``max |V_fixed - V_double|`` over :data:`SEQUENCE_ROWS` random sequences of
        :data:`SEQUENCE_STEPS` samples, V (module docstring).
    held_voltage : float
        The largest ``state_voltage`` while inputs are held for ``held_seconds`` (most of
        them clamp a wheel): how the integral drifts under a long saturation. Part of
        :attr:`worst`: a robot held against an obstacle is an operating case.
    s_over_phi : float or None
        ``max |s_fixed - s_double| / Phi`` (ISMC), else None.
    held_seconds : float
        How long the held measurement holds its inputs, s (``HELD_STEPS T_s`` from
        :func:`measure`; the declared duration once an export measured it, ``hold``).
    samples, seed : int
        The inputs it was measured on.
    inputs : tuple of int arrays
        The integer inputs ``(x, pose, velocity, ref)`` it was measured on.
    parameters : int array or None
        Their parameter rows (run-time parameters), else None.
    model : tuple of int arrays
        The model's ``(status, voltage, s, x_next)`` on those inputs.
    events : Events
        The model's counts over them.
    hold : Hold or None
        The held measurement over the declared duration (:func:`.hold.measure_hold`), or
        None for the :data:`HELD_STEPS` samples of :func:`measure`.
    """

    voltage: float
    state_voltage: float
    sequence_voltage: float
    held_voltage: float
    s_over_phi: float | None
    held_seconds: float
    samples: int
    seed: int
    inputs: tuple[IntArray, IntArray, IntArray, IntArray]
    parameters: IntArray | None
    model: tuple[IntArray, IntArray, IntArray, IntArray]
    events: Events
    hold: Any = None  # a .hold.Hold (not imported: hold uses this module)

    def figures(self, *, held: bool = True) -> dict[str, float]:
        """The figures by name (``max |dV|``, ``the state error``, ``max |dV| over 30-step
        sequences``, ``the drift over 10 s of held inputs``), V; ``held=False``: without
        the last (what the law does whatever the time held)."""
        figures = {
            "max |dV|": self.voltage,
            "the state error": self.state_voltage,
            f"max |dV| over {SEQUENCE_STEPS}-step sequences": self.sequence_voltage,
        }
        if held:
            figures[f"the drift over {self.held_seconds:g} s of held inputs"] = self.held_voltage
        return figures

    @property
    def worst(self) -> float:
        """The largest of ``voltage``, ``state_voltage``, ``sequence_voltage`` and
        ``held_voltage``, V."""
        return max(self.figures().values())

    @property
    def worst_name(self) -> str:
        """Which figure :attr:`worst` is (:meth:`figures`)."""
        figures = self.figures()
        return max(figures, key=lambda name: figures[name])

    @property
    def meets_target(self) -> bool:
        """``worst <= VOLTAGE_TARGET``."""
        return self.worst <= VOLTAGE_TARGET

    def line(self) -> str:
        """One line: the figures and what they were measured on."""
        s = "" if self.s_over_phi is None else f", max |ds|/Phi {self.s_over_phi:.1e}"
        if self.hold is None:
            held = f"after {HELD_STEPS} held samples ({self.held_seconds:g} s)"
        else:
            held = f"worst over {self.hold.rows} inputs held {self.held_seconds:g} s"
        return (
            f"max |dV| {self.voltage * 1e3:.2f} mV (state error: {self.state_voltage * 1e3:.2f}"
            f" mV; over {SEQUENCE_ROWS} sequences of {SEQUENCE_STEPS} samples:"
            f" {self.sequence_voltage * 1e3:.2f} mV; {held}: {self.held_voltage * 1e3:.2f}"
            f" mV){s} against the double law over {self.samples:,} random inputs of the range"
            f" (seed {self.seed})"
        )


_UNCLAMPED = 1.0e6
"""A voltage limit no voltage reaches: the double law then gives the voltages before the
clamp, whose derivative says what a state error does once a wheel leaves the clamp."""

HELD_ROWS, HELD_STEPS = 200, 100
"""The held-input measurement: rows of the range, each held for this many samples."""

SEQUENCE_ROWS, SEQUENCE_STEPS = 500, 30
"""The sequence measurement: this many sequences of this many samples each."""

Double = Callable[..., Any]


def _double(law: FixedLaw, robot: RobotParams, gains: Gains) -> Double:
    """``(x, pose, velocity, ref, p_si) -> outputs`` of the double law (row inputs)."""
    if law.parameters is None:
        function = laws.law_function(law.kind, robot, gains)
        return lambda x, pose, velocity, ref, p_si: function(x.T, pose.T, velocity.T, ref.T)
    parametric = laws.parametric_law_function(law.kind, robot.wheel_angles)
    return lambda x, pose, velocity, ref, p_si: parametric(x.T, pose.T, velocity.T, ref.T, p_si.T)


def _state_effect(law: FixedLaw, robot: RobotParams, gains: Gains) -> Double:
    """``(x, pose, velocity, ref, p_si, dx) -> |dV/dx dx|`` rows, ``V`` before the clamp."""
    import casadi as ca

    x, dx = ca.SX.sym("x", law.n_state), ca.SX.sym("dx", law.n_state)
    rest = [ca.SX.sym(name, size) for name, size in (("pose", 3), ("velocity", 3), ("ref", 9))]
    if law.parameters is None:
        unclamped = dataclasses.replace(robot, voltage_limit=_UNCLAMPED)
        voltage = laws.law_function(law.kind, unclamped, gains)(x, *rest)[0]
        jvp = ca.Function("state_effect", [x, *rest, dx], [ca.jtimes(voltage, x, dx)])
        return lambda xs, pose, velocity, ref, p_si, d: np.abs(
            np.asarray(jvp(xs.T, pose.T, velocity.T, ref.T, d.T)).T
        )
    p = ca.SX.sym("p", len(laws.LAW_PARAMETERS))
    voltage = laws.parametric_law_function(law.kind, robot.wheel_angles)(x, *rest, p)[0]
    jvp = ca.Function("state_effect", [x, *rest, p, dx], [ca.jtimes(voltage, x, dx)])
    column = laws.LAW_PARAMETERS.index("voltage_limit")

    def call(xs, pose, velocity, ref, p_si, d):
        q = np.array(p_si, dtype=np.float64)
        q[:, column] = _UNCLAMPED
        return np.abs(np.asarray(jvp(xs.T, pose.T, velocity.T, ref.T, q.T, d.T)).T)

    return call


def _clipped_state(law: FixedLaw, x_next: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The double law's next state with the accumulators saturated at their bound, as the
    fixed-point law does by design (:mod:`omni_toolbox.codegen.fixed.lowering.law`)."""
    out = np.array(x_next, dtype=np.float64)
    bounds = np.asarray(law.integral_bounds)
    out[:, : len(bounds)] = np.clip(out[:, : len(bounds)], -bounds, bounds)
    return out


def _held(law: FixedLaw, robot: RobotParams, gains: Gains, seed: int) -> float:
    """``max |dV/dx (x_fixed - x_double)|`` after :data:`HELD_STEPS` samples of held inputs."""
    ints, real = operating_inputs(law, gains.column("kd"), HELD_ROWS, seed + 1)
    p_int, p_si = (None, None)
    if law.parameters is not None:
        p_int, p_si = parameter_rows(law, HELD_ROWS, seed + 2)
    double = _double(law, robot, gains)
    x_fixed, x_double = ints[0], real[0]
    for _ in range(HELD_STEPS):
        x_fixed = law.evaluate_step(x_fixed, *ints[1:], p_int)[3]
        x_double = _clipped_state(law, np.asarray(double(x_double, *real[1:], p_si)[2]).T)
    dx = x_fixed / 2.0 ** np.asarray(law.state_fracs) - x_double
    effect = _state_effect(law, robot, gains)(x_double, *real[1:], p_si, dx)
    return float(np.max(effect, initial=0.0))


def _sequences(law: FixedLaw, robot: RobotParams, gains: Gains, seed: int) -> float:
    """``max |V_fixed - V_double|`` over random sequences (module docstring), V.

    Each sequence starts from a random state of the range and draws fresh inputs of the
    range every sample; with run-time parameters each sequence keeps one parameter row.
    """
    kd = gains.column("kd")
    p_int, p_si = (None, None)
    if law.parameters is not None:
        p_int, p_si = parameter_rows(law, SEQUENCE_ROWS, seed + 5)
    ints, real = operating_inputs(law, kd, SEQUENCE_ROWS, seed + 4)
    double = _double(law, robot, gains)
    x_fixed, x_double = ints[0], real[0]
    worst = 0.0
    for k in range(SEQUENCE_STEPS):
        ints, real = operating_inputs(law, kd, SEQUENCE_ROWS, seed + 100 + k)
        status, voltage, _, x_fixed = law.evaluate_step(x_fixed, *ints[1:], p_int)
        out = double(x_double, *real[1:], p_si)
        dv = np.abs(voltage / 2.0**law.voltage_frac - np.asarray(out[0]).T)[status == 0]
        worst = max(worst, float(np.max(dv, initial=0.0)))
        x_double = _clipped_state(law, np.asarray(out[2]).T)
    return worst


def measure(
    law: FixedLaw,
    robot: RobotParams,
    gains: Gains,
    *,
    samples: int = SAMPLES,
    seed: int = 0,
    held: bool = True,
) -> Accuracy:
    """The accuracy of ``law`` (module docstring); ``robot`` and ``gains`` are the baked ones
    (with run-time parameters, the wheel layout and the design values).

    ``held=False`` leaves the held figure 0 for the caller to measure over its declared
    duration (:func:`.hold.measure_hold`, as :func:`~.export.export_fixed` does).
    """
    ints, real = operating_inputs(law, gains.column("kd"), samples, seed)
    p_int, p_si = (None, None)
    if law.parameters is not None:
        # Their own stream: the same seed would reuse the inputs' random numbers.
        p_int, p_si = parameter_rows(law, samples, seed + 3)
    events = Events()
    model = law.evaluate_step(*ints, p_int, events=events)
    out = _double(law, robot, gains)(*real, p_si)
    valid = model[0] == 0
    dv = np.abs(model[1] / 2.0**law.voltage_frac - np.asarray(out[0]).T)[valid]
    dx = model[3] / 2.0 ** np.asarray(law.state_fracs) - _clipped_state(law, np.asarray(out[2]).T)
    state = _state_effect(law, robot, gains)(*real, p_si, dx)[valid]
    s_over_phi = None
    if controllers.controller(law.kind).boundary_layer:
        phi = (
            np.asarray(gains.column("phi"))
            if p_si is None
            else p_si[:, [laws.LAW_PARAMETERS.index(f"phi_{a}") for a in AXES]]
        )
        ds = np.abs(model[2] / 2.0 ** np.asarray(law.s_fracs) - np.asarray(out[1]).T) / phi
        s_over_phi = float(np.max(ds[valid], initial=0.0))
    return Accuracy(
        voltage=float(np.max(dv, initial=0.0)),
        state_voltage=float(np.max(state, initial=0.0)),
        sequence_voltage=_sequences(law, robot, gains, seed),
        held_voltage=_held(law, robot, gains, seed) if held else 0.0,
        s_over_phi=s_over_phi,
        held_seconds=HELD_STEPS * gains.sample_time if held else 0.0,
        samples=samples,
        seed=seed,
        inputs=ints,
        parameters=p_int,
        model=model,
        events=events,
    )
