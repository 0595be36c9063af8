"""The uncertainty box out of an identification, ready for ``tune --uncertainty``.

Keys as in ``examples/uncertainty.toml``: relative errors of ``mass``,
``inertia``, ``torque_constant``, ``armature_resistance``, ``wheel_radius`` and
the load bounds ``force`` (N) and ``torque`` (N m).

* An identified parameter's relative error covers its 95 % interval about the
  written value: ``max(high/value - 1, 1 - low/value)``; a fixed one gets 0
  (its value was given as exact); ``torque_constant`` covers the intervals of
  ``K_t`` and ``K_b`` both (the box scales them together).
* Where mass, inertia, ``K_t`` and ``R_a`` are not identifiable the written
  robot reproduces the fitted groups exactly, and the box carries the groups'
  intervals instead: ``mass`` the interval of ``g/M_t``, ``inertia`` that of
  ``g L/I_z``, ``torque_constant`` that of ``K_b N/R_w``, ``armature_resistance``
  0 (each of these scales its group alone, or more).
* ``wheel_radius`` is 0: the fit took the geometry as exact.
* ``force`` and ``torque`` bound the Coulomb friction of the wheels, at the
  upper ends of their intervals, as world loads: the largest ``|sum_i s_i F_i
  (cos d_i, sin d_i)|`` over the signs ``s_i`` and ``L sum_i F_i``. With
  ``--friction viscous`` each ``F_i`` also carries the viscous friction ``c |v|``
  at the upper end of ``c``'s interval, ``|v|`` bounded by the no-load rim speed
  ``voltage_limit R_w / (K_b N)`` (a rim driven within the voltage limit and
  braked by friction turns no faster); the written robot has no viscous term. Without a
  known mass the friction is in the written robot's units (``e_i g`` with its
  force gain ``g``), which is what the box needs: the same acceleration.

A relative error must stay below 1 for the box; a wider interval is capped at
0.99 and says so in ``notes``.

No box is made from a misfit (the residual diagnostics of
:mod:`~omni_toolbox.identify.diagnostics` say ``"misfit"``): the intervals then
describe the noise, not the model error, and measured cases (decimated logs, an
input delay with viscous friction, unequal motors) miss the truth by 4 to 170
of their standard deviations, so no inflation of them is a validated bound.
:func:`uncertainty_box` raises :class:`~omni_toolbox.exceptions.LogError`
naming the failed test, log, wheel and lag.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np

from omni_toolbox.exceptions import LogError
from omni_toolbox.identify.diagnostics import describe
from omni_toolbox.identify.identification import Identification
from omni_toolbox.identify.physical import GROUPS
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = ["uncertainty_box", "uncertainty_text", "write_uncertainty"]

_CAP = 0.99


def _relative(value: float, interval: tuple[float, float] | list[float] | None) -> float:
    if interval is None:
        return math.inf
    return max(interval[1] / value - 1.0, 1.0 - interval[0] / value, 0.0)


def uncertainty_box(result: Identification) -> tuple[dict[str, float], list[str]]:
    """``(box, notes)``: the uncertainty mapping (module docstring) and any caps applied.

    Raises
    ------
    LogError
        If the residual diagnostics say ``"misfit"`` (module docstring).
    """
    if result.diagnostics.misfit:
        first = describe(result.diagnostics.reasons[0])
        raise LogError(
            f"--uncertainty-out: no box written: the logs do not fit the model (misfit: "
            f"{first}); its intervals would not contain the robot. Remove the cause "
            "(delay, friction, decimation) or identify without --uncertainty-out"
        )
    robot = result.robot
    intervals = result.ci95()
    box: dict[str, float] = {}
    missing = set(result.not_identifiable)
    if missing & {"mass", "inertia", "torque_constant", "armature_resistance"}:
        by_group = [result.groups[name]["ci95"] for name, _, _ in GROUPS]
        values = [result.groups[name]["value"] for name, _, _ in GROUPS]
        box["mass"] = _relative(values[0], by_group[0])
        box["inertia"] = _relative(values[1], by_group[1])
        box["torque_constant"] = _relative(values[2], by_group[2])
        box["armature_resistance"] = 0.0
    else:
        for name in ("mass", "inertia", "armature_resistance"):
            box[name] = _relative(float(getattr(robot, name)), intervals[name])
        box["torque_constant"] = max(
            _relative(robot.torque_constant, intervals["torque_constant"]),
            _relative(float(robot.back_emf_constant), intervals["back_emf_constant"]),  # type: ignore[arg-type]
        )
    box["wheel_radius"] = 0.0
    notes = []
    for name, error in list(box.items()):
        if error >= 1.0:
            notes.append(f"{name}: relative error {error:.3g} capped at {_CAP}")
            box[name] = _CAP
    gain = robot.force_gain
    upper = np.array([max(high, 0.0) * gain for _, _, high in result.coulomb_voltage])
    viscous = result.viscous_friction
    if viscous is not None:  # c v at each rim, |v| below the no-load rim speed
        high = max(float(viscous["voltage_per_rim_speed_ci95"][1]), 0.0)
        no_load = (
            robot.voltage_limit
            * robot.wheel_radius
            / (float(robot.back_emf_constant or robot.torque_constant) * robot.gear_ratio)
        )
        upper = upper + high * gain * no_load
        notes.append(
            f"viscous rim friction (up to {high * gain:.4g} N s/m) bounded as a load of "
            f"{high * gain * no_load:.4g} N per wheel: at most the no-load rim speed "
            f"{no_load:.3g} m/s (the written robot has no viscous term)"
        )
    angles = np.asarray(robot.wheel_angles)
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    force = 0.0
    for signs in itertools.product((-1.0, 1.0), repeat=len(angles)):
        force = max(force, float(np.linalg.norm((np.array(signs) * upper) @ directions)))
    box["force"] = force
    box["torque"] = float(robot.body_radius * upper.sum())
    UncertaintySpec.from_mapping(box, source="identified box")  # what tune will read
    return box, notes


def uncertainty_text(result: Identification, box: dict[str, float], notes: list[str]) -> str:
    """The box as flat TOML with a header comment (the verdict, the notes)."""
    import tomli_w

    header = [
        "# Uncertainty box from omni-toolbox identify: relative errors cover the 95 % intervals,",
        "# force/torque bound the identified Coulomb friction as world loads.",
        f"# residual diagnostics: {result.diagnostics.verdict}",
    ]
    header += [f"# note: {note}" for note in notes]
    body: dict[str, Any] = {name: float(value) for name, value in box.items()}
    return "\n".join(header) + "\n" + tomli_w.dumps(body)


def write_uncertainty(result: Identification, path: str | Path) -> list[str]:
    """Write :func:`uncertainty_box` as :func:`uncertainty_text`; returns the notes."""
    box, notes = uncertainty_box(result)
    Path(path).write_text(uncertainty_text(result, box, notes))
    return notes
