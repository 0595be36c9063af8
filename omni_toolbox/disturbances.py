"""Disturbances acting on the plant: world-frame loads and unmodelled wheel friction.

Each kind is a frozen dataclass; a simulation takes any combination with at
most one of each kind. They enter the plant of eq. (9) as

.. math::

    P_w'' = A_w P_w' + B_w U_C + H [F_x, F_y, M]^T + H R B_k f_fric

* :class:`ConstantLoad` ``[F_x, F_y, M]`` (N, N, N m), world frame.
* :class:`StepLoad`: the same load switched on at ``t`` (s).
* :class:`SineLoad`: ``[F_x, F_y, M] sin(2 pi freq t + phase)``.
* :class:`WheelFriction`: a traction loss at each wheel rim,
  ``f_fric,i = -viscous v_i - coulomb tanh(v_i / speed)`` (N) with the rim
  speed ``v_i = R_w omega_i`` (m/s); ``tanh`` is the smooth Coulomb model.

A world load is a matched disturbance (``B_w`` has full rank): it appears in the
error dynamics (42) as ``d = -H [F_x, F_y, M]``, so ISMC rejects it when
``|d_i| < rho_i`` (eq. (51)).

Command-line syntax (:func:`parse_disturbance`)::

    constant:fx=1,fy=0,m=0
    step:fx=2,t=1
    sine:fy=1.5,freq=2[,phase=0]
    friction:viscous=0.5,coulomb=0.3[,speed=0.01]

Omitted loads are 0; ``t`` (step) and ``freq`` (sine) are required. Every value
must be finite; loads, friction coefficients, ``freq`` and ``speed`` at most
:data:`MAX_MAGNITUDE` in magnitude (1e6 N, N m, N s/m, Hz, m/s: far beyond any
mobile robot, and small enough that the simulated state stays finite).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Final

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import ParameterError
from omni_toolbox.signals import DISTURBANCE_PARAMETER_LAYOUT

if TYPE_CHECKING:
    import casadi

__all__ = [
    "DISTURBANCE_PARAMETERS",
    "MAX_MAGNITUDE",
    "ConstantLoad",
    "Disturbance",
    "SineLoad",
    "StepLoad",
    "WheelFriction",
    "disturbance_parameters",
    "friction_expression",
    "parse_disturbance",
    "world_load",
    "world_load_expression",
]

Array = npt.NDArray[np.float64]

MAX_MAGNITUDE: Final = 1e6
"""Largest magnitude of a load, friction coefficient, ``freq`` or ``speed`` (SI units)."""

# The switch-on time and the phase only shift a load in time; any finite value will do.
_UNBOUNDED: Final = ("t", "phase")


def _finite(cls_name: str, name: str, value: object, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ParameterError(f"{cls_name}.{name} must be a real number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the float range
        number = math.inf
    if not math.isfinite(number) or (positive and number <= 0.0):
        expected = "a finite number > 0" if positive else "a finite number"
        shown = repr(value) if len(repr(value)) <= 40 else "an integer beyond the float range"
        raise ParameterError(f"{cls_name}.{name} must be {expected}, got {shown}")
    if name not in _UNBOUNDED and abs(number) > MAX_MAGNITUDE:
        raise ParameterError(
            f"{cls_name}.{name} must be at most {MAX_MAGNITUDE:.0e} in magnitude, got {value!r}"
        )
    return number


class _Validated:
    _positive: tuple[str, ...] = ()
    _non_negative: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for item in fields(self):  # type: ignore[arg-type]
            value = _finite(
                type(self).__name__,
                item.name,
                getattr(self, item.name),
                positive=item.name in self._positive,
            )
            if item.name in self._non_negative and value < 0.0:
                raise ParameterError(
                    f"{type(self).__name__}.{item.name} must be >= 0, got {value!r}"
                )
            object.__setattr__(self, item.name, value)


@dataclass(frozen=True, slots=True)
class ConstantLoad(_Validated):
    """A constant world-frame force ``fx, fy`` (N) and torque ``m`` (N m)."""

    fx: float = 0.0
    fy: float = 0.0
    m: float = 0.0


@dataclass(frozen=True, slots=True)
class StepLoad(_Validated):
    """A world-frame load ``fx, fy`` (N), ``m`` (N m) applied from time ``t`` (s) on."""

    t: float
    fx: float = 0.0
    fy: float = 0.0
    m: float = 0.0
    _non_negative = ("t",)


@dataclass(frozen=True, slots=True)
class SineLoad(_Validated):
    """A world-frame load ``[fx, fy, m] sin(2 pi freq t + phase)``; freq in Hz, phase in rad."""

    freq: float
    fx: float = 0.0
    fy: float = 0.0
    m: float = 0.0
    phase: float = 0.0
    _positive = ("freq",)


@dataclass(frozen=True, slots=True)
class WheelFriction(_Validated):
    """Rim friction ``-viscous v - coulomb tanh(v / speed)`` per wheel (N s/m, N, m/s)."""

    viscous: float = 0.0
    coulomb: float = 0.0
    speed: float = 0.01
    _positive = ("speed",)
    _non_negative = ("viscous", "coulomb")


Disturbance = ConstantLoad | StepLoad | SineLoad | WheelFriction

DISTURBANCE_PARAMETERS: Final = DISTURBANCE_PARAMETER_LAYOUT.elements
"""Order of the disturbance parameter vector the compiled plant reads."""

_KINDS: Final = {
    "constant": ConstantLoad,
    "step": StepLoad,
    "sine": SineLoad,
    "friction": WheelFriction,
}


def disturbance_parameters(disturbances: Sequence[Disturbance]) -> Array:
    """The vector in the order :data:`DISTURBANCE_PARAMETERS`; at most one of each kind."""
    values = dict.fromkeys(DISTURBANCE_PARAMETERS, 0.0)
    values["step_t"] = math.inf
    values["friction_speed"] = 1.0
    seen: set[str] = set()
    for item in disturbances:
        kind = next((k for k, c in _KINDS.items() if isinstance(item, c)), None)
        if kind is None:
            raise ParameterError(
                f"disturbance must be one of {', '.join(c.__name__ for c in _KINDS.values())}, "
                f"got {item!r}"
            )
        if kind in seen:
            raise ParameterError(f"at most one {kind} disturbance may be given, got two")
        seen.add(kind)
        for item_field in fields(item):
            values[f"{kind}_{item_field.name}"] = getattr(item, item_field.name)
    values["step_t"] = min(values["step_t"], 1e300)  # finite, so the C code stays IEEE-clean
    return np.array([values[name] for name in DISTURBANCE_PARAMETERS], dtype=float)


def world_load(t: npt.ArrayLike, p: npt.ArrayLike) -> Array:
    """NumPy reference: ``[F_x, F_y, M]`` at times ``t`` (shape ``S + (3,)``) from ``p``."""
    t = np.asarray(t, dtype=float)[..., None]
    d = DISTURBANCE_PARAMETER_LAYOUT.split(np.asarray(p, dtype=float))
    on = (t >= d["step_t"]).astype(float)
    wave = np.sin(2 * np.pi * d["sine_freq"] * t + d["sine_phase"])
    return np.asarray(d["constant"] + on * d["step"] + wave * d["sine"], dtype=float)


def world_load_expression(t: casadi.SX, p: casadi.SX, *, sine: bool = True) -> casadi.SX:
    """``[F_x, F_y, M]`` (N, N, N m) at time ``t`` as CasADi SX (same as :func:`world_load`).

    ``sine=False`` leaves the sinusoidal load out (for runs that have none).
    """
    import casadi as ca

    d = DISTURBANCE_PARAMETER_LAYOUT.split(p)
    on = t >= d["step_t"]
    load = d["constant"] + on * d["step"]
    if sine:
        load = load + ca.sin(2 * math.pi * d["sine_freq"] * t + d["sine_phase"]) * d["sine"]
    return load


def friction_expression(rim_speed: casadi.SX, p: casadi.SX) -> casadi.SX:
    """Rim friction force per wheel, N (``WheelFriction``), as CasADi SX."""
    import casadi as ca

    d = DISTURBANCE_PARAMETER_LAYOUT.split(p)
    viscous, coulomb, speed = d["friction_viscous"], d["friction_coulomb"], d["friction_speed"]
    return -viscous * rim_speed - coulomb * ca.tanh(rim_speed / speed)


def _number(token: str, key: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ParameterError(f"--disturbance {token!r}: {key}={text!r} is not a number") from None
    return value


def parse_disturbance(token: str) -> Disturbance:
    """Parse ``kind:key=value,...`` (module docstring) into a disturbance.

    Raises
    ------
    ParameterError
        Naming the token and the offending part: unknown kind or key, a value that
        is not a number, a missing required key, or an out-of-range value.
    """
    kind, colon, rest = token.partition(":")
    kind = kind.strip()
    if kind not in _KINDS:
        raise ParameterError(
            f"--disturbance {token!r}: unknown kind {kind!r}; expected one of {', '.join(_KINDS)}"
        )
    cls = _KINDS[kind]
    allowed = [f.name for f in fields(cls)]
    values: dict[str, float] = {}
    for part in rest.split(",") if colon and rest.strip() else []:
        key, equals, text = part.partition("=")
        key = key.strip()
        if not equals:
            raise ParameterError(f"--disturbance {token!r}: {part!r} is not key=value")
        if key not in allowed:
            raise ParameterError(
                f"--disturbance {token!r}: unknown key {key!r} for {kind}; "
                f"expected {', '.join(allowed)}"
            )
        if key in values:
            raise ParameterError(f"--disturbance {token!r}: key {key!r} given twice")
        values[key] = _number(token, key, text.strip())
    required = [f.name for f in fields(cls) if f.default is dataclasses.MISSING]
    missing = [name for name in required if name not in values]
    if missing:
        raise ParameterError(f"--disturbance {token!r}: missing key {missing[0]!r} for {kind}")
    acting = ("viscous", "coulomb") if kind == "friction" else ("fx", "fy", "m")
    if not any(values.get(name, 0.0) != 0.0 for name in acting):
        # A token that changes nothing is almost certainly a typo; say so.
        raise ParameterError(
            f"--disturbance {token!r}: sets no load; give a nonzero {' or '.join(acting)}"
        )
    try:
        return cls(**values)
    except ParameterError as error:
        raise ParameterError(f"--disturbance {token!r}: {error}") from None
