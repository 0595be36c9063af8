"""Closed-form paths: the paper's line and circle (eq. (29), Section VI), an eight, a set point."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from omni_toolbox.trajectories.base import Reference, _Checked, _stack

__all__ = ["Circle", "ConstantPose", "FigureEight", "Line"]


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
