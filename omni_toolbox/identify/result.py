"""What ``identify`` found: :class:`Identification` and its ``--json`` object."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from omni_toolbox.identify.diagnostics import Diagnostics
from omni_toolbox.identify.logs import Log
from omni_toolbox.identify.output_error import Fit
from omni_toolbox.identify.physical import FIXABLE, Physical
from omni_toolbox.params import RobotParams

__all__ = ["Identification"]

_Z95 = 1.959963984540054
_REMEDY = (
    "weigh the robot and pass --fix mass=KG (or fix inertia or armature_resistance), "
    "or log the wheel currents i_1..i_n"
)


@dataclass(frozen=True)
class Identification:
    """Everything ``identify`` found; :meth:`to_json` is the ``--json`` object."""

    robot: RobotParams
    physical: Physical
    fit: Fit
    groups: dict[str, dict[str, Any]]
    coulomb_voltage: tuple[tuple[float, float, float], ...]
    coulomb_force: tuple[tuple[float, float, float] | None, ...]
    friction_speed: tuple[float, float, float] | None
    fit_percent: dict[str, float]
    pose_fit_percent: dict[str, float]
    validation_fit_percent: dict[str, float]
    validation: tuple[Fit, ...]
    fixed: dict[str, float]
    assumptions: tuple[str, ...]
    diagnostics: Diagnostics = field(repr=False)
    logs: tuple[Log, ...] = field(repr=False)
    validation_logs: tuple[Log, ...] = field(repr=False)
    viscous_friction: dict[str, Any] | None = None

    @property
    def not_identifiable(self) -> tuple[str, ...]:
        """Parameters the logs (with the fixes) cannot determine."""
        return tuple(
            name
            for name, ok in zip(FIXABLE, self.physical.identifiable, strict=True)
            if not ok and name not in self.fixed
        )

    @property
    def remedy(self) -> str | None:
        """The measurement that would make the missing parameters identifiable."""
        return _REMEDY if self.not_identifiable else None

    def parameters(self) -> dict[str, float]:
        """The physical parameters (the written robot's values; fixed ones as given)."""
        return {name: float(getattr(self.robot, name)) for name in FIXABLE}

    def ci95(self) -> dict[str, list[float] | None]:
        """95 % intervals; ``[v, v]`` for fixed values, None where not identifiable."""
        result: dict[str, list[float] | None] = {}
        for name in FIXABLE:
            if name in self.fixed:
                result[name] = [self.fixed[name], self.fixed[name]]
                continue
            interval = self.physical.ci95(name)
            result[name] = None if interval is None else [interval[0], interval[1]]
        return result

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` object (keys as documented in ``omni-toolbox identify --help``)."""
        friction = []
        for i, (volts, force) in enumerate(
            zip(self.coulomb_voltage, self.coulomb_force, strict=True)
        ):
            friction.append(
                {
                    "wheel": i + 1,
                    "force": None if force is None else force[0],
                    "ci95": None if force is None else [force[1], force[2]],
                    "voltage": volts[0],
                    "voltage_ci95": [volts[1], volts[2]],
                }
            )
        speed = self.friction_speed
        return {
            "parameters": self.parameters(),
            "ci95": self.ci95(),
            "groups": self.groups,
            "coulomb_friction": friction,
            "friction_speed": None
            if speed is None
            else {"value": speed[0], "ci95": [speed[1], speed[2]], "unit": "m/s"},
            "fit_percent": self.fit_percent,
            "pose_fit_percent": self.pose_fit_percent,
            "validation_fit_percent": self.validation_fit_percent,
            "not_identifiable": list(self.not_identifiable),
            "remedy": self.remedy,
            "fixed": self.fixed,
            "assumptions": list(self.assumptions),
            "viscous_friction": self.viscous_friction,
            "diagnostics": self.diagnostics.to_json(),
            "ci95_meaning": (
                "95 % confidence intervals of the true values (the residual diagnostics "
                "find the model consistent with the logs)"
                if not self.diagnostics.misfit
                else "the model's statistical 95 % intervals only, NOT 95 % intervals of the "
                "true values: the residual diagnostics say misfit"
            ),
        }
