"""Robot parameters: :class:`RobotParams`, its TOML form and the built-in default robot.

All values are SI. The paper (Kao, Chiou and Ho, ASCC 2011) publishes no
physical parameters; :meth:`RobotParams.default` is an assumption, documented
below, describing a small 24 V geared robot.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import (
    InputFileError,
    LayoutWarning,
    ParameterError,
    ParameterTypeError,
)
from omni_toolbox.tomlio import read_toml

__all__ = [
    "LAYOUT_CONDITION_LIMIT",
    "LAYOUT_CONDITION_WARNING",
    "MAX_WHEEL_ANGLE",
    "PAPER_WHEEL_ANGLES",
    "RobotArrays",
    "RobotParams",
    "stack_params",
]

PAPER_WHEEL_ANGLES: tuple[float, float, float] = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
"""Drive directions of the paper's three wheels in the body frame, rad (eq. (2))."""

LAYOUT_CONDITION_LIMIT: float = 1e6
"""Largest condition number of ``B_k`` (eq. (3)) a robot may have.

``B_w = g_f H R(theta) B_k`` (eq. (9)) inherits it (up to the scaling ``H``): the
voltages of eq. (35) for some accelerations are that many times those of others,
and round-off in them grows by the same factor. The paper's layout has 4.7 at
``L = 0.15 m``; wheels at 0, 1 and 2 deg have 9.5e4, at 0, 0.1 and 0.2 deg 9.5e6.
"""

LAYOUT_CONDITION_WARNING: float = 1e3
"""Condition number of ``B_k`` above which a valid robot draws a :class:`LayoutWarning`."""

MAX_WHEEL_ANGLE: float = 2000.0 * math.pi
"""Largest ``|d_i|``, rad (a thousand turns): beyond, the angle's rounding alone
(``|d_i|`` times 1.1e-16) would reach 1e-12 rad."""


_POSITIVE_FLOATS = (
    ("mass", "kg"),
    ("inertia", "kg m^2"),
    ("body_radius", "m"),
    ("wheel_radius", "m"),
    ("torque_constant", "N m/A"),
    ("armature_resistance", "ohm"),
    ("gear_ratio", ""),
    ("back_emf_constant", "V s/rad"),
    ("voltage_limit", "V"),
)
# The parameters eq. (9) is built from (the voltage limit only clips).
_MODEL_FIELDS = tuple(name for name, _ in _POSITIVE_FLOATS if name != "voltage_limit")


def _show(value: object) -> str:
    """``repr(value)``, shortened for huge integers (a 400-digit TOML integer)."""
    text = repr(value)
    return (
        f"an integer of {len(text)} digits" if len(text) > 40 and isinstance(value, int) else text
    )


def _to_float(value: object) -> float:
    """``float(value)``, with ``inf`` for an integer too large for a float."""
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        return math.inf


def _check_positive_real(name: str, value: object, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterTypeError(
            f"{name} must be a real number{' in ' + unit if unit else ''}, "
            f"got {value!r} of type {type(value).__name__}"
        )
    number = _to_float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise ParameterError(
            f"{name} must be a finite number > 0{' ' + unit if unit else ''}, got {_show(value)}"
        )
    return number


def _check_wheel_angles(value: object, body_radius: float) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray):
        raise ParameterTypeError(
            f"wheel_angles must be a sequence of angles in rad, got {value!r} "
            f"of type {type(value).__name__}"
        )
    angles = []
    for i, angle in enumerate(value):
        if isinstance(angle, bool) or not isinstance(angle, (int, float, np.integer, np.floating)):
            raise ParameterTypeError(
                f"wheel_angles[{i}] must be a real number in rad, got {angle!r} "
                f"of type {type(angle).__name__}"
            )
        number = _to_float(angle)
        if not math.isfinite(number) or abs(number) > MAX_WHEEL_ANGLE:
            raise ParameterError(
                f"wheel_angles[{i}] must be a finite angle in rad within +-{MAX_WHEEL_ANGLE:.0f} "
                f"(a thousand turns), got {_show(angle)}"
            )
        angles.append(number)
    if len(angles) < 3:
        raise ParameterError(
            f"wheel_angles must hold at least 3 wheels, got {len(angles)}: {tuple(angles)!r}"
        )
    b_k = np.vstack([np.cos(angles), np.sin(angles), np.full(len(angles), body_radius)])
    singular_values = np.linalg.svd(b_k, compute_uv=False)
    with np.errstate(divide="ignore"):
        condition = float(singular_values[0] / singular_values[-1])
    if not condition <= LAYOUT_CONDITION_LIMIT:
        raise ParameterError(
            f"wheel_angles {tuple(angles)!r} give a rank-deficient B_k (eq. (3)) or nearly so: "
            f"condition number {condition:.2g} above the limit {LAYOUT_CONDITION_LIMIT:.0e}; "
            "the wheels cannot produce every body force and torque; expected drive directions "
            "that span the plane"
        )
    if condition > LAYOUT_CONDITION_WARNING:
        warnings.warn(
            LayoutWarning(
                f"wheel_angles {tuple(angles)!r} give an ill-conditioned B_k (eq. (3)): "
                f"condition number {condition:.2g} above {LAYOUT_CONDITION_WARNING:.0e}; some "
                "motions need far larger voltages than others"
            ),
            stacklevel=4,
        )
    return tuple(angles)


def _check_derived(robot: RobotParams) -> None:
    """Refuse a robot whose eq. (9) quantities overflow or underflow, naming the field."""
    v = {name: np.float64(getattr(robot, name)) for name in _MODEL_FIELDS}
    with np.errstate(all="ignore"):
        motor = v["gear_ratio"] * v["torque_constant"]
        force = motor / (v["wheel_radius"] * v["armature_resistance"])
        damping = motor * v["gear_ratio"] * v["back_emf_constant"]
        damping = damping / (v["armature_resistance"] * v["wheel_radius"] ** 2)
        arm = v["body_radius"]
        quantities = {
            "force_gain g K_t/(R_w R_a)": force,
            "damping_gain g^2 K_t K_b/(R_a R_w^2)": damping,
            "b_1 ~ force_gain/M_t": force / v["mass"],
            "b_2 ~ force_gain L/I_z": force * arm / v["inertia"],
            "a_1 ~ damping_gain/M_t": damping / v["mass"],
            "a_2 ~ damping_gain L^2/I_z": damping * arm**2 / v["inertia"],
            "B_w^-1 ~ M_t/force_gain": v["mass"] / force,
            "B_w^-1 ~ I_z/(L force_gain)": v["inertia"] / (arm * force),
        }
    for what, value in quantities.items():
        if not (np.isfinite(value) and value >= np.finfo(float).tiny):
            # Name the field farthest, in orders of magnitude, from the default robot's.
            typical = RobotParams.default()
            name = max(
                _MODEL_FIELDS,
                key=lambda n: abs(np.log10(v[n]) - math.log10(getattr(typical, n))),
            )
            raise ParameterError(
                f"{name} = {float(v[name])!r} puts the eq. (9) quantity {what} out of range "
                f"({float(value):.3g}); every derived quantity must be a finite normal number"
            )


@dataclass(frozen=True, slots=True)
class RobotParams:
    """Physical parameters of an omnidirectional robot with ``n >= 3`` omni wheels.

    Validated on construction: every bad value raises :class:`ValueError`
    (:class:`~omni_toolbox.exceptions.ParameterError`) or :class:`TypeError`
    (:class:`~omni_toolbox.exceptions.ParameterTypeError`) naming the field,
    the value and what was expected.

    Parameters
    ----------
    mass : float
        ``M_t``, total mass, kg (eq. (1)).
    inertia : float
        ``I_z``, yaw moment of inertia about the centre, kg m^2 (eq. (1)).
    body_radius : float
        ``L``, distance from the centre to each wheel contact, m (eq. (2)).
    wheel_radius : float
        ``R_w``, wheel radius, m (eq. (5)).
    torque_constant : float
        Motor ``K_t``, N m/A, at the motor shaft (eq. (6)).
    armature_resistance : float
        ``R_a``, ohm (eq. (6)).
    gear_ratio : float
        ``n``, motor turns per wheel turn. The paper is direct drive (1.0); a
        gearbox scales the torque at the wheel by ``n`` and the back-EMF by
        ``n`` again, so damping scales by ``n^2`` (eq. (9)).
    back_emf_constant : float or None
        ``K_b``, V s/rad. ``None`` (the default) means equal to
        ``torque_constant``, as in the paper (exact in SI units for an ideal
        motor). After construction the field always holds a float.
    wheel_angles : tuple of float
        Drive-direction angle ``d_i`` of each wheel in the body frame, rad.
        Default: the paper's ``(0, 2 pi/3, 4 pi/3)``.
    voltage_limit : float
        Largest wheel voltage magnitude the drive can apply, V.
    encoder_ppr : int
        Encoder pulses per wheel revolution; decoded x4 (quadrature), so one
        wheel turn is ``4 * encoder_ppr`` counts.

    Examples
    --------
    >>> robot = RobotParams.default()
    >>> robot.n_wheels
    3
    >>> RobotParams(mass=-1, inertia=0.1, body_radius=0.1, wheel_radius=0.03,
    ...             torque_constant=0.02, armature_resistance=5)
    Traceback (most recent call last):
    ...
    omni_toolbox.exceptions.ParameterError: mass must be a finite number > 0 kg, got -1
    """

    mass: float
    inertia: float
    body_radius: float
    wheel_radius: float
    torque_constant: float
    armature_resistance: float
    gear_ratio: float = 1.0
    back_emf_constant: float | None = None
    wheel_angles: tuple[float, ...] = field(default=PAPER_WHEEL_ANGLES)
    voltage_limit: float = 24.0
    encoder_ppr: int = 500

    def __post_init__(self) -> None:
        # The back-EMF constant defaults to K_t (paper, eq. (6)); filling it in
        # here means every consumer sees one float and no None.
        if self.back_emf_constant is None:
            object.__setattr__(self, "back_emf_constant", self.torque_constant)
        for name, unit in _POSITIVE_FLOATS:
            object.__setattr__(self, name, _check_positive_real(name, getattr(self, name), unit))
        object.__setattr__(
            self, "wheel_angles", _check_wheel_angles(self.wheel_angles, self.body_radius)
        )
        ppr = self.encoder_ppr
        if isinstance(ppr, bool) or not isinstance(ppr, (int, np.integer)):
            raise ParameterTypeError(
                f"encoder_ppr must be a whole number of pulses per revolution, got {ppr!r} "
                f"of type {type(ppr).__name__}"
            )
        if ppr <= 0:
            raise ParameterError(f"encoder_ppr must be a whole number > 0, got {ppr!r}")
        object.__setattr__(self, "encoder_ppr", int(ppr))
        _check_derived(self)

    # -- derived quantities --------------------------------------------------------

    @property
    def n_wheels(self) -> int:
        """Number of wheels ``n``."""
        return len(self.wheel_angles)

    @property
    def force_gain(self) -> float:
        """``g K_t / (R_w R_a)``: wheel traction force per volt at standstill, N/V (eq. (8))."""
        motor = self.gear_ratio * self.torque_constant
        return motor / (self.wheel_radius * self.armature_resistance)

    @property
    def damping_gain(self) -> float:
        """``g^2 K_t K_b / (R_a R_w^2)``: traction force per rim speed, N s/m (eqs. (8)-(9))."""
        k_b = float(self.back_emf_constant)  # type: ignore[arg-type]  # filled in __post_init__
        return (
            self.gear_ratio**2
            * self.torque_constant
            * k_b
            / (self.armature_resistance * self.wheel_radius**2)
        )

    @property
    def counts_per_wheel_turn(self) -> int:
        """Encoder counts per wheel revolution after x4 quadrature decoding."""
        return 4 * self.encoder_ppr

    # -- construction -------------------------------------------------------------------

    @classmethod
    def default(cls) -> RobotParams:
        """The built-in default robot, also in ``examples/default_robot.toml``.

        An assumption (the paper publishes no parameters): a 6 kg, 0.15 m
        radius three-wheel robot on 30 mm omni wheels, driven by 24 V DC
        motors with ``K_t = 0.026 N m/A``, ``R_a = 7.1 ohm`` and a 14:1 gearbox,
        and 500-pulse encoders. Its free wheel speed at 24 V is about
        ``24 / (14 * 0.026) = 66 rad/s`` (2 m/s at the rim) and its standstill
        traction per wheel is about ``14 * 0.026 * 24 / (7.1 * 0.03) = 41 N``.
        """
        return cls(
            mass=6.0,
            inertia=0.08,
            body_radius=0.15,
            wheel_radius=0.03,
            torque_constant=0.026,
            armature_resistance=7.1,
            gear_ratio=14.0,
            voltage_limit=24.0,
            encoder_ppr=500,
        )

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "robot") -> RobotParams:
        """Build from a flat mapping of field names; unknown or missing keys are errors.

        ``source`` names where the mapping came from, for the error messages.
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise InputFileError(
                f"{source}: unknown key {unknown[0]!r}; expected one of {', '.join(sorted(known))}"
            )
        required = [f.name for f in fields(cls) if f.default is dataclasses.MISSING]
        missing = [name for name in required if name not in values]
        if missing:
            raise InputFileError(f"{source}: missing required key {missing[0]!r}")
        kwargs = dict(values)
        if "wheel_angles" in kwargs and isinstance(kwargs["wheel_angles"], list):
            kwargs["wheel_angles"] = tuple(kwargs["wheel_angles"])
        try:
            return cls(**kwargs)
        except (ParameterError, ParameterTypeError) as error:
            raise type(error)(f"{source}: {error}") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> RobotParams:
        """Read a flat TOML file whose keys are the field names (SI units).

        Raises
        ------
        InputFileError
            If the file is not valid TOML, has an unknown key or misses a required one.
        ParameterError, ParameterTypeError
            If a value is out of range or of the wrong type.
        """
        values = read_toml(path, what="robot file")
        return cls.from_mapping(values, source=str(path))

    def to_dict(self) -> dict[str, Any]:
        """All fields as plain Python values (``wheel_angles`` as a list), in field order."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values["wheel_angles"] = list(self.wheel_angles)
        return values

    def to_toml(self, path: str | Path) -> None:
        """Write every field to a flat TOML file that :meth:`from_toml` reads back exactly."""
        import tomli_w

        Path(path).write_text(tomli_w.dumps(self.to_dict()))


@dataclass(frozen=True, slots=True)
class RobotArrays:
    """A batch of robots as arrays with a leading batch axis, for the vectorised model.

    It has the attributes of :class:`RobotParams` that the model reads, each an
    array of shape ``(B,)`` (``wheel_angles``: ``(B, n)``), so every function of
    :mod:`omni_toolbox.model` accepts it in place of one robot. Build it with
    :func:`stack_params`.
    """

    mass: npt.NDArray[np.float64]
    inertia: npt.NDArray[np.float64]
    body_radius: npt.NDArray[np.float64]
    wheel_radius: npt.NDArray[np.float64]
    torque_constant: npt.NDArray[np.float64]
    armature_resistance: npt.NDArray[np.float64]
    gear_ratio: npt.NDArray[np.float64]
    back_emf_constant: npt.NDArray[np.float64]
    wheel_angles: npt.NDArray[np.float64]
    voltage_limit: npt.NDArray[np.float64]

    @property
    def n_wheels(self) -> int:
        """Number of wheels, shared by the batch."""
        return int(self.wheel_angles.shape[-1])

    @property
    def force_gain(self) -> npt.NDArray[np.float64]:
        """Per robot ``g K_t / (R_w R_a)``, N/V (eq. (8))."""
        motor = self.gear_ratio * self.torque_constant
        return motor / (self.wheel_radius * self.armature_resistance)

    @property
    def damping_gain(self) -> npt.NDArray[np.float64]:
        """Per robot ``g^2 K_t K_b / (R_a R_w^2)``, N s/m (eqs. (8)-(9))."""
        return (
            self.gear_ratio**2
            * self.torque_constant
            * self.back_emf_constant
            / (self.armature_resistance * self.wheel_radius**2)
        )


def stack_params(robots: Sequence[RobotParams]) -> RobotArrays:
    """Stack validated robots into :class:`RobotArrays` (all must have the same wheel count)."""
    if not robots:
        raise ParameterError("stack_params needs at least one robot, got an empty sequence")
    counts = {robot.n_wheels for robot in robots}
    if len(counts) != 1:
        raise ParameterError(
            f"stack_params needs robots with one wheel count, got counts {sorted(counts)}"
        )

    def column(name: str) -> npt.NDArray[np.float64]:
        return np.array([getattr(robot, name) for robot in robots], dtype=float)

    return RobotArrays(**{item.name: column(item.name) for item in fields(RobotArrays)})
