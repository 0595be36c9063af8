"""Reference trajectories ``P_des(t)`` (eq. (29)) with their first and second derivatives.

Each trajectory is a frozen dataclass with one method, :meth:`evaluate`, that
is vectorised in ``t``: for ``t`` of shape ``S`` it returns a
:class:`Reference` whose three arrays have shape ``S + (3,)`` in the order
``[x, y, theta]`` of :mod:`omni_toolbox.conventions`.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from omni_toolbox.conventions import REFERENCE, wrap_angle
from omni_toolbox.exceptions import InputFileError, ParameterTypeError, TrajectoryError

__all__ = [
    "SMOOTHSTEP_PEAKS",
    "Circle",
    "ConstantPose",
    "FigureEight",
    "Line",
    "Reference",
    "ShapedStart",
    "Trajectory",
    "Waypoints",
    "reference_matrix",
    "smoothstep",
]

Array = npt.NDArray[np.float64]


class Reference(NamedTuple):
    """``P_des``, ``P_des'`` and ``P_des''``, each of shape ``S + (3,)`` (m, m, rad; per s, s^2)."""

    pose: Array
    velocity: Array
    acceleration: Array


class Trajectory(Protocol):
    """Anything with a vectorised ``evaluate(t) -> Reference``."""

    def evaluate(self, t: npt.ArrayLike) -> Reference:  # pragma: no cover - protocol
        """The reference and its derivatives at times ``t`` (s)."""
        ...


def reference_matrix(trajectory: Trajectory, t: npt.ArrayLike) -> Array:
    """The reference as one array of shape ``S + (9,)``, order ``conventions.REFERENCE``.

    Raises
    ------
    TrajectoryError
        If the trajectory gives a non-finite value (naming the signal and the time).
    """
    ref = trajectory.evaluate(t)
    matrix = np.concatenate([ref.pose, ref.velocity, ref.acceleration], axis=-1)
    bad = ~np.isfinite(matrix)
    if np.any(bad):
        index = np.argwhere(bad)[0]
        time = np.broadcast_to(np.asarray(t, dtype=float), matrix.shape[:-1])[tuple(index[:-1])]
        raise TrajectoryError(
            f"the trajectory {type(trajectory).__name__} gives {REFERENCE[index[-1]]} = "
            f"{matrix[tuple(index)]} at t = {time:g} s; a reference must be finite"
        )
    return matrix


def _real(owner: str, name: str, value: object) -> float:
    """A finite real number (Python or NumPy scalar), else an error naming ``owner.name``."""
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise ParameterTypeError(
            f"{owner}.{name} must be a real number, got {value!r} of type {type(value).__name__}"
        )
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the float range
        number = math.inf
    if not math.isfinite(number):
        shown = (
            repr(value) if len(repr(value)) <= 40 else f"an integer of {len(repr(value))} digits"
        )
        raise TrajectoryError(f"{owner}.{name} must be finite, got {shown}")
    return number


def _reals(owner: str, name: str, value: object, size: int) -> tuple[float, ...]:
    """``size`` finite real numbers, else an error naming ``owner.name``."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise ParameterTypeError(
            f"{owner}.{name} must be a sequence of {size} real numbers, got {value!r} "
            f"of type {type(value).__name__}"
        )
    items = list(value)
    if len(items) != size:
        raise TrajectoryError(f"{owner}.{name} must hold {size} numbers, got {len(items)}")
    return tuple(_real(owner, f"{name}[{i}]", item) for i, item in enumerate(items))


class _Checked:
    """Validates the fields named in ``_sizes`` (0: a scalar) on construction."""

    __slots__ = ()
    _sizes: ClassVar[tuple[tuple[str, int], ...]] = ()

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, size in self._sizes:
            value = getattr(self, name)
            checked = _reals(owner, name, value, size) if size else _real(owner, name, value)
            object.__setattr__(self, name, checked)


def _stack(x: Array, y: Array, theta: Array) -> Array:
    return np.stack(np.broadcast_arrays(x, y, theta), axis=-1)


@dataclass(frozen=True, slots=True)
class Line(_Checked):
    """A straight line at constant velocity: ``P_des = start + velocity t``.

    The paper's line is ``Line(velocity=(0.16, 0.2, 0.0))``: ``x_des = 0.16 t``,
    ``y_des = 0.2 t``, ``theta_des = 0`` (Section VI).

    Parameters
    ----------
    velocity : tuple of 3 float
        ``[x', y', theta']`` in m/s, m/s, rad/s.
    start : tuple of 3 float
        Pose at ``t = 0``, m, m, rad.
    """

    velocity: tuple[float, float, float]
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _sizes = (("velocity", 3), ("start", 3))

    def evaluate(self, t: npt.ArrayLike) -> Reference:
        """See :class:`Trajectory`."""
        t = np.asarray(t, dtype=float)[..., None]
        velocity = np.asarray(self.velocity, dtype=float)
        pose = np.asarray(self.start, dtype=float) + velocity * t
        return Reference(pose, np.broadcast_to(velocity, pose.shape).copy(), np.zeros_like(pose))


@dataclass(frozen=True, slots=True)
class Circle(_Checked):
    """A circle at constant angular rate, heading held constant.

    ``x_des = c_x + r cos(w t + phase)``, ``y_des = c_y + r sin(w t + phase)``,
    ``theta_des = heading``. The paper's circle is ``Circle(radius=0.2,
    angular_rate=pi/2)``: one turn in 4 s (Section VI).
    """

    radius: float
    angular_rate: float
    center: tuple[float, float] = (0.0, 0.0)
    phase: float = 0.0
    heading: float = 0.0
    _sizes = (("radius", 0), ("angular_rate", 0), ("center", 2), ("phase", 0), ("heading", 0))

    def evaluate(self, t: npt.ArrayLike) -> Reference:
        """See :class:`Trajectory`."""
        t = np.asarray(t, dtype=float)
        r, w = self.radius, self.angular_rate
        angle = w * t + self.phase
        c, s = np.cos(angle), np.sin(angle)
        zero = np.zeros_like(t)
        return Reference(
            _stack(self.center[0] + r * c, self.center[1] + r * s, zero + self.heading),
            _stack(-r * w * s, r * w * c, zero),
            _stack(-r * w**2 * c, -r * w**2 * s, zero),
        )


@dataclass(frozen=True, slots=True)
class FigureEight(_Checked):
    """A figure eight (lemniscate of Gerono), heading held constant.

    ``x_des = a sin(w t)``, ``y_des = (a/2) sin(2 w t)``: one eight every ``2 pi / w`` s.
    """

    amplitude: float
    angular_rate: float
    center: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    _sizes = (("amplitude", 0), ("angular_rate", 0), ("center", 2), ("heading", 0))

    def evaluate(self, t: npt.ArrayLike) -> Reference:
        """See :class:`Trajectory`."""
        t = np.asarray(t, dtype=float)
        a, w = self.amplitude, self.angular_rate
        zero = np.zeros_like(t)
        s1, c1 = np.sin(w * t), np.cos(w * t)
        s2, c2 = np.sin(2 * w * t), np.cos(2 * w * t)
        return Reference(
            _stack(self.center[0] + a * s1, self.center[1] + 0.5 * a * s2, zero + self.heading),
            _stack(a * w * c1, a * w * c2, zero),
            _stack(-a * w**2 * s1, -2 * a * w**2 * s2, zero),
        )


@dataclass(frozen=True, slots=True)
class ConstantPose(_Checked):
    """A set point: ``P_des = pose`` with zero derivatives (regulation)."""

    pose: tuple[float, float, float]
    _sizes = (("pose", 3),)

    def evaluate(self, t: npt.ArrayLike) -> Reference:
        """See :class:`Trajectory`."""
        shape = (*np.shape(t), 3)
        pose = np.broadcast_to(np.asarray(self.pose, dtype=float), shape).copy()
        return Reference(pose, np.zeros(shape), np.zeros(shape))


_CSV_COLUMNS = ("t", "x", "y", "theta")
_DECIMAL = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
"""A number as a CSV holds it: digits, one decimal point, an exponent; no ``_``, inf or nan."""


def _delimiter_hint(header: Sequence[str]) -> str:
    """A note for a header that is one field holding tabs or semicolons: the delimiter."""
    if len(header) == 1 and any(mark in header[0] for mark in ("\t", ";")):
        return "; the file is not comma-separated (tabs or semicolons): use commas"
    return ""


def _numeric(name: str, value: object) -> Array:
    """``value`` as a float array if it holds only real numbers (no None, str or bool)."""
    array = np.asarray(value)
    if array.dtype.kind not in "iuf":
        raise ParameterTypeError(
            f"Waypoints.{name} must be an array of real numbers, got {value!r} "
            f"(dtype {array.dtype})"
        )
    return array.astype(float)


@dataclass(frozen=True, slots=True, eq=False)
class Waypoints:
    """User waypoints ``(t, x, y, theta)`` joined by a C^2 cubic spline.

    The spline is clamped (zero velocity) at the first and last waypoint, so a
    robot may start and stop at rest; before the first and after the last
    waypoint the pose is held with zero velocity and acceleration.

    Parameters
    ----------
    times : array, shape (K,)
        Strictly increasing, s; ``K >= 2``.
    poses : array, shape (K, 3)
        ``[x, y, theta]`` in m, m, rad. ``theta`` is used as given (no unwrapping).
    """

    times: Array
    poses: Array

    def __post_init__(self) -> None:
        times, poses = _numeric("times", self.times), _numeric("poses", self.poses)
        if times.ndim != 1 or times.size < 2:
            raise TrajectoryError(f"waypoints need at least 2 times, got shape {times.shape}")
        if poses.shape != (times.size, 3):
            raise TrajectoryError(
                f"waypoint poses must have shape ({times.size}, 3), got {poses.shape}"
            )
        for row, (time, pose) in enumerate(zip(times, poses, strict=True)):
            if not (np.isfinite(time) and np.all(np.isfinite(pose))):
                raise TrajectoryError(f"waypoint {row}: t, x, y, theta must be finite")
            if row and time <= times[row - 1]:
                raise TrajectoryError(
                    f"waypoint {row}: t = {time} must be greater than the previous t = "
                    f"{times[row - 1]}"
                )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "poses", poses)

    @classmethod
    def from_csv(cls, path: str | Path) -> Waypoints:
        """Read a CSV with a header holding the columns ``t,x,y,theta`` (any order, extra allowed).

        Errors name the file and the line: a missing column, a value that is not
        a number, NaN, or a non-increasing ``t``.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8-sig")  # a leading BOM is not part of 't'

        except FileNotFoundError:
            raise InputFileError(f"{path}: waypoint file not found") from None
        except IsADirectoryError:
            raise InputFileError(f"{path}: waypoint file is a directory, expected CSV") from None
        except UnicodeDecodeError:
            raise InputFileError(f"{path}: not a CSV text file (not UTF-8)") from None
        reader = csv.DictReader(text.splitlines())
        header = [name.strip() for name in (reader.fieldnames or [])]
        repeated = [name for name in _CSV_COLUMNS if header.count(name) > 1]
        if repeated:
            raise InputFileError(
                f"{path}: column {repeated[0]!r} appears {header.count(repeated[0])} times in "
                f"the header {','.join(header)}; expected each of t,x,y,theta once"
            )
        missing = [name for name in _CSV_COLUMNS if name not in header]
        if missing:
            raise InputFileError(
                f"{path}: missing column {missing[0]!r}; expected a header with t,x,y,theta, "
                f"got {','.join(header) or 'nothing'}" + _delimiter_hint(header)
            )
        reader.fieldnames = header
        rows: list[list[float]] = []
        for line_number, record in enumerate(reader, start=2):
            values = []
            for name in _CSV_COLUMNS:
                raw = (record.get(name) or "").strip()
                if not _DECIMAL.fullmatch(raw):  # float() also takes "1_000", "inf", "nan"
                    raise InputFileError(
                        f"{path}:{line_number}: column {name!r} must be a decimal number "
                        f"such as 0.25 or 1e-3, got {raw!r}" + _delimiter_hint(header)
                    )
                value = float(raw)
                if not math.isfinite(value):
                    raise InputFileError(
                        f"{path}:{line_number}: column {name!r} must be finite, got {raw!r}"
                    )
                values.append(value)
            if rows and values[0] <= rows[-1][0]:
                raise InputFileError(
                    f"{path}:{line_number}: t = {values[0]:g} must be greater than the previous "
                    f"t = {rows[-1][0]:g}"
                )
            rows.append(values)
        if len(rows) < 2:
            raise InputFileError(f"{path}: need at least 2 waypoints, got {len(rows)}")
        data = np.array(rows)
        return cls(times=data[:, 0], poses=data[:, 1:])

    def evaluate(self, t: npt.ArrayLike) -> Reference:
        """See :class:`Trajectory`."""
        from scipy.interpolate import CubicSpline

        spline = CubicSpline(self.times, self.poses, axis=0, bc_type="clamped")
        t = np.asarray(t, dtype=float)
        inside = np.clip(t, self.times[0], self.times[-1])
        outside = ((t < self.times[0]) | (t > self.times[-1]))[..., None]
        pose = spline(inside)
        velocity = np.where(outside, 0.0, spline(inside, 1))
        acceleration = np.where(outside, 0.0, spline(inside, 2))
        return Reference(pose, velocity, acceleration)


SMOOTHSTEP_PEAKS = (1.0, 1.875, 10.0 / math.sqrt(3.0), 60.0)
"""``max |beta^(j)|`` over ``[0, 1]`` for ``j = 0..3`` of :func:`smoothstep` (closed form:
``beta' = 30 u^2 (1-u)^2`` peaks at ``u = 1/2``, ``beta'' = 60 u (1-u)(1-2u)`` at
``u = (3 - sqrt 3)/6``, the third derivative ``60 (1 - 6u + 6u^2)`` at the ends)."""


def smoothstep(u: npt.ArrayLike) -> tuple[Array, Array, Array]:
    """The quintic smooth step ``beta(u) = 10 u^3 - 15 u^4 + 6 u^5`` and its two derivatives.

    ``beta(0) = 0``, ``beta(1) = 1`` and ``beta', beta''`` vanish at both ends, so a
    blend by ``beta`` is C2 at both. ``u`` is clipped to ``[0, 1]`` (constant outside).
    """
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    beta = u**3 * (10.0 + u * (-15.0 + 6.0 * u))
    slope = 30.0 * u**2 * (1.0 - u) ** 2
    curvature = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    return beta, slope, curvature


@dataclass(frozen=True, slots=True)
class ShapedStart:
    """A path that starts at the robot's pose and velocity and joins ``path`` by ``join_time``.

    With ``c(t) = c_0 + c_1 t``, ``c_0 = start - P(0)`` (heading difference wrapped to
    ``(-pi, pi]``), ``c_1 = start_velocity - P'(0)`` and ``g(t) = 1 - beta(t / T_j)``
    (:func:`smoothstep`),

    .. math::

        P_{ref}(t) = P(t) + g(t) c(t),\\quad
        P_{ref}' = P' + g' c + g c_1,\\quad
        P_{ref}'' = P'' + g'' c + 2 g' c_1,

    so ``P_ref(0) = start`` and ``P_ref'(0) = start_velocity`` (the error starts at 0
    for a robot there), ``P_ref''(0) = P''(0)``, and from ``T_j`` on ``P_ref`` is the path
    itself, joined C2 (``g, g', g''`` vanish at ``T_j``; the third derivative jumps there).
    The correction's third derivative ``g''' c + 3 g'' c_1`` is bounded with
    :data:`SMOOTHSTEP_PEAKS` (:mod:`design.intersample` uses it). Before ``t = 0`` the
    reference is ``P + c`` (``g = 1``).

    Parameters
    ----------
    path : Trajectory
        The scenario's reference (eq. (29)).
    start : tuple of 3 float
        The robot's initial pose, m, m, rad.
    join_time : float
        ``T_j > 0``, s.
    start_velocity : tuple of 3 float
        The robot's initial velocity, m/s, m/s, rad/s (default at rest).
    """

    path: Trajectory
    start: tuple[float, float, float]
    join_time: float
    start_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        owner = "ShapedStart"
        object.__setattr__(self, "start", _reals(owner, "start", self.start, 3))
        object.__setattr__(
            self, "start_velocity", _reals(owner, "start_velocity", self.start_velocity, 3)
        )
        join = _real(owner, "join_time", self.join_time)
        if join <= 0.0:
            raise TrajectoryError(f"ShapedStart.join_time must be > 0 s, got {join:g}")
        object.__setattr__(self, "join_time", join)
        if not callable(getattr(self.path, "evaluate", None)):
            raise ParameterTypeError(
                f"ShapedStart.path must be a Trajectory (with evaluate(t)), got {self.path!r}"
            )

    @property
    def offsets(self) -> tuple[Array, Array]:
        """``c_0`` and ``c_1`` of the class docstring, shape (3,) each."""
        begin = self.path.evaluate(0.0)
        offset = np.asarray(self.start, dtype=float) - begin.pose
        offset[2] = wrap_angle(offset[2])
        return offset, np.asarray(self.start_velocity, dtype=float) - begin.velocity

    def evaluate(self, t: npt.ArrayLike) -> Reference:
        """See :class:`Trajectory`."""
        t = np.asarray(t, dtype=float)
        ref = self.path.evaluate(t)
        c0, c1 = self.offsets
        beta, slope, curvature = smoothstep(t / self.join_time)
        gap = (1.0 - beta)[..., None]
        rate = (-slope / self.join_time)[..., None]
        bend = (-curvature / self.join_time**2)[..., None]
        offset = c0 + c1 * t[..., None]
        return Reference(
            ref.pose + gap * offset,
            ref.velocity + rate * offset + gap * c1,
            ref.acceleration + bend * offset + 2.0 * rate * c1,
        )
