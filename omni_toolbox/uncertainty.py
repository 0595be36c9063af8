"""The uncertainty spec: how far the real robot may be from the nominal one.

A spec is a box: each uncertain robot parameter lies within a relative error
of its nominal value, and an external world-frame load acts on the robot
(eq. (1)). It is read from a TOML file whose keys are all optional::

    mass = 0.2                 # M_t within +-20 %
    inertia = 0.2              # I_z within +-20 %
    torque_constant = 0.1      # K_t (and the back-EMF constant with it) within +-10 %
    armature_resistance = 0.2  # R_a within +-20 % (copper heats up)
    wheel_radius = 0.05        # R_w within +-5 %
    force = 2.0                # |[F_x, F_y]| <= 2 N, world frame
    torque = 0.2               # |M| <= 0.2 N m

Keys left out take the value of :meth:`UncertaintySpec.default` (the values
above, also in ``examples/uncertainty.toml``); ``0`` declares a parameter
exact. Unknown keys are errors naming the key.

The ``torque_constant`` error scales the back-EMF constant ``K_b`` by the same
factor: both come from the motor's magnetic flux, so a weaker magnet lowers them
together. A robot whose ``K_b`` differs from ``K_t`` (other units, a datasheet
value) keeps its ratio: ``K_t = 0.026``, ``K_b = 0.03`` at -10 % become
``0.0234`` and ``0.027``. The body radius and the wheel angles are taken as
exact: they are fixed by the chassis drawing.

:meth:`UncertaintySpec.perturb` is the one place a perturbed robot is built;
:meth:`UncertaintySpec.corners` and :meth:`UncertaintySpec.weakest_corner` call it.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from omni_toolbox.exceptions import InputFileError, ParameterError, ParameterTypeError
from omni_toolbox.params import RobotParams
from omni_toolbox.tomlio import read_toml

__all__ = ["RELATIVE_PARAMETERS", "WEAKEST_SIGNS", "UncertaintySpec"]

RELATIVE_PARAMETERS = (
    "mass",
    "inertia",
    "torque_constant",
    "armature_resistance",
    "wheel_radius",
)
"""The robot parameters with a relative error, as named in :class:`RobotParams`."""

WEAKEST_SIGNS = {
    "mass": 1.0,
    "inertia": 1.0,
    "torque_constant": -1.0,
    "armature_resistance": 1.0,
    "wheel_radius": 1.0,
}
"""The corner with the least acceleration per volt: heavier, weaker motors, hotter, bigger wheels.

Each sign lowers the force gain ``g K_t / (R_w R_a)`` per unit of mass and inertia (eq. (8)).
"""


def _check(name: str, value: object, *, relative: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterTypeError(
            f"uncertainty {name} must be a real number, got {value!r} of type "
            f"{type(value).__name__}"
        )
    number = float(value)
    if relative and not (math.isfinite(number) and 0.0 <= number < 1.0):
        raise ParameterError(
            f"uncertainty {name} must be a relative error in [0, 1) (0.2 for +-20 %), got {value!r}"
        )
    if not relative and not (math.isfinite(number) and number >= 0.0):
        unit = "N" if name == "force" else "N m"
        raise ParameterError(
            f"uncertainty {name} must be a finite bound >= 0 {unit}, got {value!r}"
        )
    return number


@dataclass(frozen=True, slots=True)
class UncertaintySpec:
    """A box of plants around the nominal robot (module docstring).

    Parameters
    ----------
    mass, inertia, torque_constant, armature_resistance, wheel_radius : float
        Relative errors in ``[0, 1)``: the true value is in
        ``nominal * [1 - err, 1 + err]``.
    force : float
        Bound of the world-frame planar load ``|[F_x, F_y]|``, N (eq. (1)).
    torque : float
        Bound of the load moment ``|M|``, N m (eq. (1)).
    """

    mass: float = 0.2
    inertia: float = 0.2
    torque_constant: float = 0.1
    armature_resistance: float = 0.2
    wheel_radius: float = 0.05
    force: float = 2.0
    torque: float = 0.2

    def __post_init__(self) -> None:
        for name in RELATIVE_PARAMETERS:
            object.__setattr__(self, name, _check(name, getattr(self, name), relative=True))
        for name in ("force", "torque"):
            object.__setattr__(self, name, _check(name, getattr(self, name), relative=False))

    @classmethod
    def default(cls) -> UncertaintySpec:
        """The documented default spec (module docstring, ``examples/uncertainty.toml``)."""
        return cls()

    @classmethod
    def from_mapping(
        cls, values: Mapping[str, Any], *, source: str = "uncertainty"
    ) -> UncertaintySpec:
        """Build from a flat mapping; missing keys take the default, unknown keys are errors."""
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise InputFileError(
                f"{source}: unknown key {unknown[0]!r}; expected some of {', '.join(known)}"
            )
        try:
            return cls(**dict(values))
        except (ParameterError, ParameterTypeError) as error:
            raise type(error)(f"{source}: {error}") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> UncertaintySpec:
        """Read a flat TOML file (module docstring)."""
        values = read_toml(path, what="uncertainty file")
        return cls.from_mapping(values, source=str(path))

    def to_dict(self) -> dict[str, float]:
        """Every field, in field order (flat TOML values)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def corners(self, robot: RobotParams) -> list[RobotParams]:
        """The ``2^k`` corner robots of the box, ``k`` the number of nonzero relative errors.

        ``torque_constant`` scales ``back_emf_constant`` by the same factor
        (one physical constant). The nominal robot when every error is 0.
        """
        active = [name for name in RELATIVE_PARAMETERS if getattr(self, name) > 0.0]
        robots = []
        for signs in itertools.product((-1.0, 1.0), repeat=len(active)):
            robots.append(self.perturb(robot, dict(zip(active, signs, strict=True))))
        return robots

    def perturb(self, robot: RobotParams, fractions: Mapping[str, float]) -> RobotParams:
        """``robot`` with each named parameter at ``nominal (1 + f err)``, ``f`` in ``[-1, 1]``.

        Parameters
        ----------
        robot : RobotParams
            The nominal robot.
        fractions : mapping of str to float
            Parameter name (one of :data:`RELATIVE_PARAMETERS`) to ``f``; names left
            out keep their nominal value.

        Returns
        -------
        RobotParams
            The perturbed robot. ``back_emf_constant`` is scaled by the factor of
            ``torque_constant`` (module docstring), not set equal to it.
        """
        changes: dict[str, float] = {}
        for name, fraction in fractions.items():
            if name not in RELATIVE_PARAMETERS:
                raise ParameterError(
                    f"perturb: unknown parameter {name!r}; expected one of "
                    f"{', '.join(RELATIVE_PARAMETERS)}"
                )
            if not -1.0 <= fraction <= 1.0:
                raise ParameterError(
                    f"perturb: fraction of {name} must be in [-1, 1], got {fraction}"
                )
            changes[name] = getattr(robot, name) * (1.0 + fraction * getattr(self, name))
        if "torque_constant" in changes:
            scale = changes["torque_constant"] / robot.torque_constant
            changes["back_emf_constant"] = float(robot.back_emf_constant) * scale  # type: ignore[arg-type]
        return dataclasses.replace(robot, **changes)  # type: ignore[arg-type]

    def weakest_corner(self, robot: RobotParams) -> RobotParams:
        """The corner of :data:`WEAKEST_SIGNS`: least acceleration per volt, most voltage needed."""
        return self.perturb(robot, WEAKEST_SIGNS)
