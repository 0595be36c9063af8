"""User waypoints joined by a C^2 cubic spline, and their CSV file."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from omni_toolbox.csvtext import decimal_fault
from omni_toolbox.exceptions import InputFileError, ParameterTypeError, TrajectoryError
from omni_toolbox.trajectories.base import Array, Reference

__all__ = ["Waypoints"]

_CSV_COLUMNS = ("t", "x", "y", "theta")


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
                fault = decimal_fault(raw)  # float() also takes "1_000", "inf", "nan"
                if fault == "infinite":
                    raise InputFileError(
                        f"{path}:{line_number}: column {name!r} must be finite, got {raw!r}"
                    )
                if fault is not None:
                    raise InputFileError(
                        f"{path}:{line_number}: column {name!r} must be a decimal number "
                        f"such as 0.25 or 1e-3, got {raw!r}" + _delimiter_hint(header)
                    )
                values.append(float(raw))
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
