"""The shaped start: a path joined C2 from the robot's pose and velocity (``design.start``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from omni_toolbox.conventions import wrap_angle
from omni_toolbox.exceptions import ParameterTypeError, TrajectoryError
from omni_toolbox.trajectories.base import Array, Reference, Trajectory, _real, _reals

__all__ = ["SMOOTHSTEP_PEAKS", "ShapedStart", "smoothstep"]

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
