"""Declared ranges that make no sense for a fixed-point export, refused in one line.

:func:`export_fixed <omni_toolbox.codegen.fixed.export.export_fixed>` calls these on the
ranges it is given (a default range is never refused here):

* :func:`check_resolution`: a range must span at least :data:`MIN_STEPS` LSBs of the format
  its values are read in (a position error in the position format, the heading error in
  binary-angle counts); below, the step refuses every input but a few integers
  (``--error-range 1e-300`` accepted only an error of exactly 0);
* :func:`check_speeds`: a velocity range at most :data:`SPEED_MARGIN` times the fastest the
  drives can move the robot (:func:`fastest`, at no load and the voltage limit); beyond, the
  formats are spent on speeds the robot never reaches (``--velocity-range 1e6`` cost the PID
  a 26 V error after 100 held samples);
* :func:`check_design_parameters`: with run-time parameters, ``set_parameters`` must accept
  the design values of ``<API>_STATE_INIT``;
* :func:`check_accuracy`: the measured error (:class:`~.accuracy.Accuracy`) at most
  :data:`GROSS_SHARE` of the voltage limit (``--parameter-range 16`` measured a state error
  of 1,153 V on the ISMC); between the 5 mV target and it the CLI warns.

Messages start with the keyword of :func:`~.export.export_fixed` (``error_range``,
``velocity_range``, ``parameter_range``, ...); :data:`RANGE_OPTIONS` maps them to the
options of ``omni-toolbox export`` (``omni_toolbox.app.cli.options.options_named``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from omni_toolbox.codegen.fixed.lowering.nodes import frac_for
from omni_toolbox.codegen.fixed.lowering.ranges import OperatingRange
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.params import RobotParams

__all__ = [
    "GROSS_SHARE",
    "MIN_STEPS",
    "RANGE_OPTIONS",
    "SPEED_MARGIN",
    "check_accelerations",
    "check_accuracy",
    "check_design_parameters",
    "check_pose_holds_errors",
    "check_resolution",
    "check_speeds",
    "fastest",
    "shown",
    "strongest",
]

MIN_STEPS = 256
"""Fewest LSBs a declared range spans (8 bits of resolution)."""

SPEED_MARGIN = 10.0
"""A declared velocity is at most this many times :func:`fastest`."""

GROSS_SHARE = 0.01
"""Largest measured error (:attr:`~.accuracy.Accuracy.worst`) as a share of the voltage
limit: beyond, the export is refused (0.24 V at 24 V, 41 steps of a 12-bit PWM)."""

RANGE_OPTIONS: Mapping[str, str] = {
    "pose_range": "--pose-range",
    "error_range": "--error-range",
    "velocity_range": "--velocity-range",
    "acceleration_range": "--acceleration-range",
    "parameter_range": "--parameter-range",
    "hold_seconds": "--hold-duration",
}
"""The keyword of each range -> its option of ``omni-toolbox export``."""

_UNITS = {
    "error_range": ("m", "m", "rad"),
    "velocity_range": ("m/s", "m/s", "rad/s"),
    "acceleration_range": ("m/s^2", "m/s^2", "rad/s^2"),
}
_TURN = 2.0 * math.pi / 2.0**32
"""One count of a binary angle, rad."""


def _refuse(keyword: str, axis: int | None, value: float, why: str, expected: str) -> None:
    where = "" if axis is None else f" {AXES[axis]}"
    unit = "m" if axis is None else _UNITS[keyword][axis]
    raise ParameterError(f"{keyword}{where} {value:g} {unit} {why}; expected {expected}")


def check_resolution(box: OperatingRange, given: Sequence[str]) -> None:
    """Each range of ``given`` (keywords) spans at least :data:`MIN_STEPS` LSBs.

    Raises
    ------
    ParameterError
        Naming the keyword, the axis, the value and the smallest accepted value.
    """
    pose_frac = frac_for(box.pose)
    if "pose_range" in given and box.pose * 2.0**pose_frac < MIN_STEPS:
        least = MIN_STEPS * 2.0**-60
        _refuse("pose_range", None, box.pose, f"is below {MIN_STEPS} LSBs", f">= {least:.3g} m")
    if "error_range" in given:
        for axis in (0, 1):
            least = MIN_STEPS * 2.0**-pose_frac
            if box.error[axis] < least:
                why = (
                    f"is below {MIN_STEPS} LSBs of the position format (Q{pose_frac}, pose"
                    f" range {box.pose:g} m)"
                )
                _refuse("error_range", axis, box.error[axis], why, f">= {least:.3g} m")
        least = MIN_STEPS * _TURN
        if box.error[2] < least:
            why = f"is below {MIN_STEPS} counts of the binary heading (2^32 a turn)"
            _refuse("error_range", 2, box.error[2], why, f">= {least:.3g} rad")
    for keyword, bounds in (
        ("velocity_range", box.velocity),
        ("acceleration_range", box.acceleration),
    ):
        if keyword not in given:
            continue
        for axis, bound in enumerate(bounds):
            if bound * 2.0 ** frac_for(bound) < MIN_STEPS:
                least = MIN_STEPS * 2.0**-60
                unit = _UNITS[keyword][axis]
                why = f"is below {MIN_STEPS} LSBs of the finest format (Q60)"
                _refuse(keyword, axis, bound, why, f">= {least:.3g} {unit}")


def fastest(robot: RobotParams) -> tuple[float, float, float]:
    """The fastest the drives move ``robot`` per axis at no load and the voltage limit.

    A wheel's rim speed is at most ``V_max K / D`` (``K`` :attr:`~.RobotParams.force_gain`,
    ``D`` :attr:`~.RobotParams.damping_gain`: the back EMF then takes the whole voltage);
    a body speed ``v`` in direction ``phi`` needs ``|v cos(phi - delta_i)|`` of wheel ``i``
    (eq. (1)), so the fastest in any direction is the rim speed over
    ``min_phi max_i |cos(phi - delta_i)|`` (the heading turns any direction into the world's
    x or y), and the fastest turn is the rim speed over ``L``.
    """
    rim = robot.voltage_limit * robot.force_gain / robot.damping_gain
    phi = np.linspace(0.0, math.pi, 3601)[:, None]
    delta = np.asarray(robot.wheel_angles)[None, :] + math.pi / 2.0
    share = float(np.min(np.max(np.abs(np.cos(phi - delta)), axis=1)))
    linear = rim / max(share, 1e-12)
    return (linear, linear, rim / robot.body_radius)


def check_speeds(box: OperatingRange, robot: RobotParams, given: Sequence[str]) -> None:
    """A given velocity range at most :data:`SPEED_MARGIN` times :func:`fastest`.

    Raises
    ------
    ParameterError
        Naming the axis, the value, the robot's fastest and the largest accepted value.
    """
    if "velocity_range" not in given:
        return
    for axis, (bound, top) in enumerate(zip(box.velocity, fastest(robot), strict=True)):
        if bound > SPEED_MARGIN * top:
            unit = _UNITS["velocity_range"][axis]
            why = (
                f"is above {SPEED_MARGIN:g} times the fastest the drives move the robot"
                f" ({top:.3g} {unit} at no load and {robot.voltage_limit:g} V)"
            )
            _refuse("velocity_range", axis, bound, why, f"<= {SPEED_MARGIN * top:.3g} {unit}")


def strongest(robot: RobotParams) -> tuple[float, float, float]:
    """An upper bound of the acceleration the drives give ``robot`` per axis, from rest.

    Every wheel pushing its most, ``V_max K`` (``K`` :attr:`~.RobotParams.force_gain`), all
    in the one direction (more than any layout gives): ``n V_max K / M_t`` along x and y
    and ``n V_max K L / I_z`` about z (eq. (1)).
    """
    force = robot.n_wheels * robot.voltage_limit * robot.force_gain
    linear = force / robot.mass
    return (linear, linear, force * robot.body_radius / robot.inertia)


def check_accelerations(box: OperatingRange, robot: RobotParams, given: Sequence[str]) -> None:
    """A given acceleration range at most :data:`SPEED_MARGIN` times :func:`strongest`.

    Raises
    ------
    ParameterError
        Naming the axis, the value, the bound and the largest accepted value.
    """
    if "acceleration_range" not in given:
        return
    for axis, (bound, top) in enumerate(zip(box.acceleration, strongest(robot), strict=True)):
        if bound > SPEED_MARGIN * top:
            unit = _UNITS["acceleration_range"][axis]
            why = (
                f"is above {SPEED_MARGIN:g} times the most the drives can accelerate the robot"
                f" ({top:.3g} {unit}: every wheel at {robot.voltage_limit:g} V, from rest)"
            )
            _refuse("acceleration_range", axis, bound, why, f"<= {SPEED_MARGIN * top:.3g} {unit}")


def check_pose_holds_errors(box: OperatingRange, given: Sequence[str]) -> None:
    """The pose range at least the x and y error ranges (``e = ref - pose`` of two
    positions of the pose range is checked against the error range).

    Raises
    ------
    ParameterError
        Led by the range given (``pose_range`` where it was, else ``error_range``): the
        value and the least (or largest) accepted.
    """
    widest = max(box.error[0], box.error[1])
    if widest <= box.pose:
        return
    if "pose_range" in given or "error_range" not in given:
        raise ParameterError(
            f"pose_range {box.pose:g} m is below the x, y error range {widest:g} m the"
            f" positions must hold; expected a pose range of at least {widest:g} m"
        )
    axis = 0 if box.error[0] >= box.error[1] else 1
    _refuse(
        "error_range",
        axis,
        box.error[axis],
        f"is above the pose range {box.pose:g} m",
        f"<= {box.pose:g} m, or a wider pose range",
    )


def check_design_parameters(law: object) -> None:
    """With run-time parameters: ``set_parameters`` accepts the design values.

    Raises
    ------
    ParameterError
        Naming the first parameter whose design value its own range refuses.
    """
    from omni_toolbox import laws
    from omni_toolbox.codegen.fixed.lowering.lowered import FixedLaw
    from omni_toolbox.codegen.fixed.lowering.parameters import check_parameters

    assert isinstance(law, FixedLaw)
    box = law.parameters
    if box is None:
        return
    design = box.to_int(np.asarray(box.values))
    if bool(check_parameters(law.kind, box, design)[0]):
        return
    for i, (lo, hi) in box.limits().items():
        if not lo <= int(design[0, i]) <= hi:
            name = laws.LAW_PARAMETERS[i]
            raise ParameterError(
                f"parameter {name}: its design value {box.values[i]:g} is {int(design[0, i])}"
                f" in its format, outside the integers [{lo}, {hi}] set_parameters accepts;"
                " expected a value its format can hold (check the robot and gains files)"
            )
    raise ParameterError(
        "parameters: the design values break T_s rho < Phi in the integers set_parameters"
        " checks; expected T_s rho < Phi with some margin"
    )


def shown(value: object) -> str:
    """A declared range as typed: ``0.5,0.5,0.5`` or ``10``."""
    values = value if isinstance(value, tuple | list) else (value,)
    return ",".join(f"{float(v):g}" for v in values)


def check_accuracy(
    worst: float, voltage_limit: float, given: Mapping[str, object], *, what: str
) -> None:
    """The measured error ``worst`` (V) at most :data:`GROSS_SHARE` of ``voltage_limit``.

    ``given``: the ranges declared (keyword -> value), the first of which the message
    names (else ``fixed-point export``); ``what``: which figure ``worst`` is
    (:attr:`~.accuracy.Accuracy.worst_name`).

    Raises
    ------
    ParameterError
        Naming the declared range, the measured error and the largest accepted one.
    """
    limit = GROSS_SHARE * voltage_limit
    if worst <= limit:
        return
    order = ("parameter_range", "velocity_range", "acceleration_range", "error_range")
    named = [k for k in (*order, "pose_range") if k in given]
    head = "fixed-point export:"
    if named:
        head = f"{named[0]} {shown(given[named[0]])}:"
    raise ParameterError(
        f"{head} {what} of the export measured {worst:.4g} V, above {limit:.3g} V"
        f" ({GROSS_SHARE:.0%} of the {voltage_limit:g} V voltage limit); expected a narrower"
        " range"
    )
