"""The declared operating range of a fixed-point export (:class:`OperatingRange`).

Every Q format of the generated program follows from this box by interval
analysis (:mod:`omni_toolbox.codegen.fixed.lowering.program`). The defaults are the box
the float law was instrumented on (default robot): pose +-10 m, position and
heading errors +-0.5 m / 0.5 rad, velocities +-1.5 m/s, +-6 rad/s, reference
accelerations +-2 m/s^2, +-20 rad/s^2. A design's own velocity envelope and
error bound (recorded in ``gains.spec`` by ``omni-toolbox tune``) widen the box
where they are larger; they never shrink it below the defaults, because the
paper's scenarios start 0.17 m off the path. Each range can also be declared
(:func:`operating_range`; the ``--pose-range``, ``--error-range``, ``--velocity-range``
and ``--acceleration-range`` options of ``omni-toolbox export --real fixed``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains

__all__ = ["DEFAULT_RANGE", "OperatingRange", "operating_range"]


def _triple(name: str, values: Sequence[float], unit: str) -> tuple[float, float, float]:
    items = tuple(float(v) for v in values)
    if len(items) != 3 or not all(math.isfinite(v) and v > 0.0 for v in items):
        raise ParameterError(f"{name} must be 3 finite numbers > 0 ({unit}), got {values!r}")
    return (items[0], items[1], items[2])


@dataclass(frozen=True, slots=True)
class OperatingRange:
    """The box of inputs the fixed-point program is proven for (SI units).

    Attributes
    ----------
    pose : float
        ``|x|, |y|`` of the pose and of the reference position, m (the heading is a
        binary angle: any value).
    error : tuple of 3 float
        ``|e|`` per axis (eq. (30)), m, m, rad; the heading error is wrapped first.
    velocity : tuple of 3 float
        ``|P_w'|`` and ``|P_des'|`` per axis, m/s, m/s, rad/s.
    acceleration : tuple of 3 float
        ``|P_des''|`` per axis, m/s^2, m/s^2, rad/s^2.
    """

    pose: float = 10.0
    error: tuple[float, float, float] = (0.5, 0.5, 0.5)
    velocity: tuple[float, float, float] = (1.5, 1.5, 6.0)
    acceleration: tuple[float, float, float] = (2.0, 2.0, 20.0)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.pose) and 0.0 < self.pose <= 1.0e4):
            raise ParameterError(f"pose_range must be a number in (0, 1e4] m, got {self.pose!r}")
        object.__setattr__(self, "pose", float(self.pose))
        object.__setattr__(self, "error", _triple("error_range", self.error, "m, m, rad"))
        if self.error[2] >= math.pi:
            raise ParameterError(
                f"error_range theta must be < pi rad (the heading error is wrapped into"
                f" [-pi, pi)), got {self.error[2]!r}"
            )
        object.__setattr__(
            self, "velocity", _triple("velocity_range", self.velocity, "m/s, m/s, rad/s")
        )
        object.__setattr__(
            self,
            "acceleration",
            _triple("acceleration_range", self.acceleration, "m/s^2, m/s^2, rad/s^2"),
        )

    def lines(self) -> list[str]:
        """The box as text lines (header comment)."""
        return [
            f"  |x|, |y| of pose and ref  <= {self.pose:g} m",
            f"  |e| (x, y, theta)         <= {', '.join(f'{v:g}' for v in self.error)} m, m, rad",
            f"  |P_w'|, |P_des'|          <= {', '.join(f'{v:g}' for v in self.velocity)}"
            " m/s, m/s, rad/s",
            f"  |P_des''|                 <= {', '.join(f'{v:g}' for v in self.acceleration)}"
            " m/s^2, m/s^2, rad/s^2",
        ]


DEFAULT_RANGE = OperatingRange()
"""The default box (module docstring)."""


def _widened(default: tuple[float, float, float], recorded: object) -> tuple[float, float, float]:
    if not isinstance(recorded, list | tuple) or len(recorded) != 3:
        return default
    try:
        values = [float(v) for v in recorded]
    except (TypeError, ValueError):
        return default
    if not all(math.isfinite(v) and v > 0.0 for v in values):
        return default
    return (
        max(default[0], values[0]),
        max(default[1], values[1]),
        max(default[2], values[2]),
    )


Triple = tuple[float, float, float]


def operating_range(
    gains: Gains,
    *,
    pose: float | None = None,
    error: Sequence[float] | None = None,
    velocity: Sequence[float] | None = None,
    acceleration: Sequence[float] | None = None,
) -> OperatingRange:
    """The box of an export of ``gains``: the defaults widened by the design's record,
    or the ranges given.

    ``gains.spec["velocity_envelope"]`` and ``gains.spec["error_bound"]`` (written by
    ``omni-toolbox tune``) widen the velocity and error ranges. A range given here
    replaces its default and the record: ``pose`` (m, ``--pose-range``), ``error``
    (m, m, rad, ``--error-range``), ``velocity`` (m/s, m/s, rad/s, ``--velocity-range``)
    and ``acceleration`` (m/s^2, m/s^2, rad/s^2, ``--acceleration-range``). Outside the
    box the program returns ``ERR_INPUT`` (positions, errors and rates are checked at run
    time).

    Raises
    ------
    ParameterError
        A range that is not 3 finite numbers > 0, or a heading error range of pi or more.
    """

    box = OperatingRange(
        pose=DEFAULT_RANGE.pose if pose is None else pose,
        error=_chosen(error, _widened(DEFAULT_RANGE.error, gains.spec.get("error_bound"))),
        velocity=_chosen(
            velocity, _widened(DEFAULT_RANGE.velocity, gains.spec.get("velocity_envelope"))
        ),
        acceleration=_chosen(acceleration, DEFAULT_RANGE.acceleration),
    )
    for name, declared, key in (
        ("error", box.error, "error_bound"),
        ("velocity", box.velocity, "velocity_envelope"),
    ):
        recorded = _widened((0.0, 0.0, 0.0), gains.spec.get(key))
        if any(d < r for d, r in zip(declared, recorded, strict=True)):
            warnings.warn(
                f"the declared {name} range {', '.join(f'{v:g}' for v in declared)} is below"
                f" the design's recorded {key} {', '.join(f'{v:g}' for v in recorded)}:"
                " where the design expects to operate the program returns ERR_INPUT (0 V)",
                stacklevel=2,
            )
    return box


def _chosen(given: Sequence[float] | None, default: Triple) -> Triple:
    return default if given is None else tuple(given)  # type: ignore[return-value]
