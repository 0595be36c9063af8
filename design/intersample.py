"""How far the reference moves within one sample: the bounds the sampled certificate needs.

The controller reads ``P_des``, ``P_des'`` and ``P_des''`` at ``t_k`` and holds its
command until ``t_k + T_s``; the plant sees the reference change in between.
:func:`intersample_bounds` gives, for every sample ``k`` of a design scenario and
every ``tau`` in ``[0, T_s]``, proven bounds of

* ``|P_des''(t_k + tau) - P_des''(t_k)|`` (``acceleration``),
* ``|P_des'(t_k + tau) - P_des'(t_k)|`` (``velocity``),
* ``|theta_des'(t_k + tau)|`` (``yaw_rate``),

from each trajectory's closed form (:mod:`omni_toolbox.trajectories`):

* :class:`~omni_toolbox.trajectories.Line`, :class:`~omni_toolbox.trajectories.ConstantPose`:
  the velocity is constant, so both variations are 0 and the yaw rate is the line's.
* :class:`~omni_toolbox.trajectories.Circle` (radius ``R``, rate ``w``): every component
  of ``P_des'''`` is at most ``R |w|^3`` and of ``P_des''`` at most ``R w^2`` in
  magnitude, so the mean-value theorem gives ``T_s R |w|^3`` and ``T_s R w^2``.
* :class:`~omni_toolbox.trajectories.FigureEight` (``a``, ``w``): ``|x'''| <= a |w|^3``,
  ``|y'''| <= 4 a |w|^3``, ``|x''| <= a w^2``, ``|y''| <= 2 a w^2``.
* :class:`~omni_toolbox.trajectories.Waypoints`: the clamped cubic spline has a
  piecewise-constant third derivative and a piecewise-linear second derivative, so
  ``max |P_des'''|`` is the largest piece coefficient and ``max |P_des''|`` the largest
  value at a knot; outside the waypoints the pose is held, so a sample whose interval
  holds the first or the last waypoint time also gets the jump of ``P_des''`` there.

* :class:`~omni_toolbox.trajectories.ShapedStart` (a path joined from the robot's start
  by ``T_j``): the path's own bounds plus, on the samples whose interval meets
  ``[0, T_j]``, those of the correction ``g c``: with ``|c(t)| <= |c_0| + |c_1| T_j``
  and the peaks ``beta_j`` of :data:`~omni_toolbox.trajectories.SMOOTHSTEP_PEAKS`,
  the third derivative of ``g c`` is at most ``beta_3 |c| / T_j^3 + 3 beta_2 |c_1| / T_j^2``,
  the second ``beta_2 |c| / T_j^2 + 2 beta_1 |c_1| / T_j`` and the first
  ``beta_1 |c| / T_j + |c_1|`` (per axis).

Any other trajectory has no such bound here, and the certificate says so
(:class:`~omni_toolbox.exceptions.SpecError`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import SpecError
from omni_toolbox.trajectories import (
    SMOOTHSTEP_PEAKS,
    Circle,
    ConstantPose,
    FigureEight,
    Line,
    ShapedStart,
    Trajectory,
    Waypoints,
)

__all__ = ["IntersampleBounds", "intersample_bounds"]

Array = npt.NDArray[np.float64]


class IntersampleBounds(NamedTuple):
    """Per sample ``(N, 3)``, ``(N, 3)`` and ``(N,)``: see the module docstring."""

    acceleration: Array
    velocity: Array
    yaw_rate: Array


def intersample_bounds(
    trajectory: Trajectory, times: Array, sample_time: float
) -> IntersampleBounds:
    """Bounds of the reference's motion over ``[t_k, t_k + T_s]`` (module docstring).

    Parameters
    ----------
    trajectory : Trajectory
        The design scenario's reference.
    times : ndarray, shape (N,)
        The sample times ``t_k``, s.
    sample_time : float
        ``T_s``, s.
    """
    count = len(times)
    ones = np.ones((count, 3))
    if isinstance(trajectory, Line | ConstantPose):
        yaw = abs(trajectory.velocity[2]) if isinstance(trajectory, Line) else 0.0
        return IntersampleBounds(0.0 * ones, 0.0 * ones, np.full(count, yaw))
    if isinstance(trajectory, Circle):
        radius, rate = abs(trajectory.radius), abs(trajectory.angular_rate)
        jerk = np.array([1.0, 1.0, 0.0]) * radius * rate**3
        peak = np.array([1.0, 1.0, 0.0]) * radius * rate**2
        return IntersampleBounds(sample_time * jerk * ones, sample_time * peak * ones, 0.0 * times)
    if isinstance(trajectory, FigureEight):
        size, rate = abs(trajectory.amplitude), abs(trajectory.angular_rate)
        jerk = np.array([1.0, 4.0, 0.0]) * size * rate**3
        peak = np.array([1.0, 2.0, 0.0]) * size * rate**2
        return IntersampleBounds(sample_time * jerk * ones, sample_time * peak * ones, 0.0 * times)
    if isinstance(trajectory, Waypoints):
        return _waypoints(trajectory, np.asarray(times, dtype=float), sample_time)
    if isinstance(trajectory, ShapedStart):
        return _shaped(trajectory, np.asarray(times, dtype=float), sample_time)
    raise SpecError(
        f"the certificate needs a bound of how far the reference moves within a sample, and "
        f"trajectory {type(trajectory).__name__} has none (supported: Line, Circle, "
        "FigureEight, ConstantPose, Waypoints, ShapedStart)"
    )


def _waypoints(path: Waypoints, times: Array, sample_time: float) -> IntersampleBounds:
    """The spline bounds of the module docstring."""
    from scipy.interpolate import CubicSpline

    spline = CubicSpline(path.times, path.poses, axis=0, bc_type="clamped")
    jerk = 6.0 * np.max(np.abs(spline.c[0]), axis=0)  # (3,): the cubic coefficients
    knots = spline(path.times, 2)  # P_des'' is linear between knots: extremes there
    peak = np.max(np.abs(knots), axis=0)
    jump = np.maximum(np.abs(knots[0]), np.abs(knots[-1]))
    start, end = float(path.times[0]), float(path.times[-1])
    # The held pose outside [start, end] has P_des'' = 0: a jump where an interval holds an end.
    crosses = ((times <= start) & (times + sample_time >= start)) | (
        (times <= end) & (times + sample_time >= end)
    )
    acceleration = sample_time * jerk + np.where(crosses[:, None], jump, 0.0)
    velocity = sample_time * peak * np.ones((len(times), 3))
    yaw_now = np.abs(path.evaluate(times).velocity[:, 2])
    return IntersampleBounds(acceleration, velocity, yaw_now + sample_time * peak[2])


def _shaped(path: ShapedStart, times: Array, sample_time: float) -> IntersampleBounds:
    """The path's bounds plus the join correction's (module docstring)."""
    base = intersample_bounds(path.path, times, sample_time)
    c0, c1 = (np.abs(v) for v in path.offsets)
    join = path.join_time
    _, b1, b2, b3 = SMOOTHSTEP_PEAKS
    size = c0 + c1 * join  # |c(t)| on [0, T_j]
    jerk = b3 * size / join**3 + 3.0 * b2 * c1 / join**2
    peak = b2 * size / join**2 + 2.0 * b1 * c1 / join
    rate = b1 * size / join + c1
    meets = ((times + sample_time >= 0.0) & (times <= join))[:, None]
    return IntersampleBounds(
        base.acceleration + np.where(meets, sample_time * jerk, 0.0),
        base.velocity + np.where(meets, sample_time * peak, 0.0),
        base.yaw_rate + np.where(meets[:, 0], rate[2] + sample_time * peak[2], 0.0),
    )
