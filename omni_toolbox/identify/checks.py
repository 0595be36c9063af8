"""The checks on the logs before a fit: excitation, jumps, currents, duplicates."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import LogError
from omni_toolbox.identify.logs import Log
from omni_toolbox.params import RobotParams

__all__ = [
    "EXCITATION_THRESHOLD",
    "JUMP_FACTOR",
    "check_currents",
    "check_distinct",
    "check_excitation",
    "check_jumps",
    "check_voltages",
]

Array = npt.NDArray[np.float64]

EXCITATION_THRESHOLD = 1e-3
"""Share of the voltage power below which a body axis counts as not excited."""


def check_excitation(logs: Sequence[Log], robot: RobotParams) -> None:
    """Raise :class:`LogError` when the logs leave a body axis (x, y, theta) unexcited.

    Each axis is driven by its generalised voltage ``B_c u`` (``B_c`` the rows
    ``cos d_i``, ``sin d_i``, ``1`` of eq. (3)); an axis whose share of the
    voltage power is below :data:`EXCITATION_THRESHOLD` cannot be identified.
    """
    angles = np.asarray(robot.wheel_angles)
    b_c = np.vstack([np.cos(angles), np.sin(angles), np.ones_like(angles)])
    voltage = np.vstack([log.voltage for log in logs])
    power = float(np.mean(voltage**2))
    names = ", ".join(log.name for log in logs)
    if power == 0.0:
        raise LogError(f"{names}: every voltage is 0: nothing is excited")
    share = np.mean((voltage @ b_c.T) ** 2, axis=0) / np.sum(b_c**2, axis=1) / power
    if share[2] < EXCITATION_THRESHOLD:
        raise LogError(f"{names}: theta not excited: inertia cannot be identified")
    if share[0] < EXCITATION_THRESHOLD and share[1] < EXCITATION_THRESHOLD:
        raise LogError(
            f"{names}: x and y not excited: mass (the force gain over mass) cannot be identified"
        )
    for log in logs:
        assert log.wheel_angle is not None
        spread = np.ptp(log.wheel_angle, axis=0)
        quantum = 2 * math.pi / (log.counts_per_turn or 1e9)
        if np.any(spread < 10 * quantum) or np.any(spread == 0.0):
            wheel = int(np.argmin(spread)) + 1
            raise LogError(f"{log.name}: wheel {wheel} hardly moves: its motion cannot be fitted")


JUMP_FACTOR = 20.0
"""A wheel faster than this times the guess's no-load speed: a wrapped or glitched counter."""


def check_jumps(logs: Sequence[Log], robot: RobotParams) -> None:
    """Raise :class:`LogError` when a wheel angle jumps between two samples.

    The limit is :data:`JUMP_FACTOR` times the no-load wheel speed of the
    ``--robot`` guess, ``voltage_limit / (K_b N)``: a 16-bit counter that wraps
    jumps by 65,536 counts in one sample, thousands of times faster than any
    wheel the drives can turn.
    """
    k_b = float(robot.back_emf_constant or robot.torque_constant) * robot.gear_ratio
    limit = JUMP_FACTOR * robot.voltage_limit / k_b
    for log in logs:
        angle = _angles(log)
        steps = np.abs(np.diff(angle, axis=0)) / np.diff(log.t)[:, None]
        if not np.any(steps > limit):
            continue
        row, wheel = np.unravel_index(int(np.argmax(steps)), steps.shape)
        jump = float(angle[row + 1, wheel] - angle[row, wheel])
        if log.counts_per_turn is not None:
            column = f"count_{wheel + 1}"
            size = f"{jump * log.counts_per_turn / (2 * math.pi):.0f} counts"
        else:
            column, size = f"phi_{wheel + 1}", f"{jump:.6g} rad"
        raise LogError(
            f"{log.name}: {column} jumps by {size} from sample {row + 1} to {row + 2} (a wheel "
            f"speed of {steps[row, wheel]:.3g} rad/s, over {JUMP_FACTOR:g} times the no-load "
            f"speed {limit / JUMP_FACTOR:.3g} rad/s of the --robot guess): a wrapped or "
            "glitched counter; unwrap the counts before identifying"
        )


def check_currents(logs: Sequence[Log], validate: Sequence[Log]) -> None:
    """Raise :class:`LogError` when some estimation logs have currents and others do not."""
    with_currents = [log.name for log in logs if log.current is not None]
    if with_currents and len(with_currents) != len(logs):
        missing = next(log.name for log in logs if log.current is None)
        raise LogError(
            f"{missing}: no current columns i_1..i_n, but {with_currents[0]} has them; "
            "give the currents in every log or in none"
        )


def check_distinct(logs: Sequence[Log], validate: Sequence[Log]) -> None:
    """Raise :class:`LogError` when two logs share a name or hold the same run.

    A log given twice counts its samples twice (the intervals narrow by ``sqrt 2``
    with no new information) and a held-out log equal to an estimation log
    validates nothing; two logs with one name could not be told apart in the report.
    """
    seen: dict[str, str] = {}
    every = [(log, "log") for log in logs] + [(log, "--validate log") for log in validate]
    for index, (log, role) in enumerate(every):
        for other, other_role in every[:index]:
            if (
                log.t.shape == other.t.shape
                and np.array_equal(log.voltage, other.voltage)
                and np.array_equal(log.wheel_angle, other.wheel_angle)  # type: ignore[arg-type]
            ):
                what = (
                    "a held-out log must be another run"
                    if "--validate" in role + other_role
                    else "the same run twice would count its samples twice"
                )
                raise LogError(
                    f"{log.name} ({role}): the same run as {other.name} ({other_role}); {what}"
                )
        if log.name in seen:
            raise LogError(
                f"{log.name}: two logs have this name ({seen[log.name]} and {role}); "
                "give each log its own name"
            )
        seen[log.name] = role


def _angles(log: Log) -> Array:
    """The logged wheel angles (a log for identify always has them)."""
    assert log.wheel_angle is not None
    return log.wheel_angle


def check_voltages(logs: Sequence[Log], robot: RobotParams, *, what: str = "log") -> None:
    """Raise :class:`LogError` when a logged voltage exceeds the robot's ``voltage_limit``.

    The ``u_i`` of a log are the applied voltages, which the drive clips at the
    limit: one above it is a unit slip (millivolts), a commanded rather than an
    applied voltage, or a wrong ``voltage_limit`` in ``--robot``.
    """
    limit = robot.voltage_limit
    for log in logs:
        peak = np.abs(log.voltage)
        if not np.any(peak > limit * (1.0 + 1e-9)):
            continue
        row, wheel = np.unravel_index(int(np.argmax(peak)), peak.shape)
        value = float(log.voltage[row, wheel])
        hint = (
            "it looks like millivolts: give volts"
            if abs(value) / 1000.0 <= limit and abs(value) > 20.0 * limit
            else f"give the applied voltages (the drive clips at {limit:g} V), or correct "
            "voltage_limit in --robot"
        )
        raise LogError(
            f"{log.name}: column 'u_{wheel + 1}' row {row + 1}: {value:.6g} V, beyond the "
            f"robot's voltage_limit {limit:g} V ({what} voltages must be volts within it); {hint}"
        )
