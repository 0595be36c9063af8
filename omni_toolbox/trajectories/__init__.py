"""Reference trajectories ``P_des(t)`` (eq. (29)) with their first and second derivatives.

Each trajectory is a frozen dataclass with one method, :meth:`evaluate`, that
is vectorised in ``t``: for ``t`` of shape ``S`` it returns a
:class:`Reference` whose three arrays have shape ``S + (3,)`` in the order
``[x, y, theta]`` of :mod:`omni_toolbox.conventions`.

Modules: :mod:`.base` (the :class:`Reference` and the protocol), :mod:`.paths` (the
paper's line and circle, a figure eight, a set point), :mod:`.waypoints` (a spline through
user waypoints, from CSV) and :mod:`.shaped` (the shaped start that joins a path from the
robot's pose, ``design.start``).
"""

from __future__ import annotations

from omni_toolbox.trajectories.base import Reference, Trajectory, reference_matrix
from omni_toolbox.trajectories.paths import Circle, ConstantPose, FigureEight, Line
from omni_toolbox.trajectories.shaped import SMOOTHSTEP_PEAKS, ShapedStart, smoothstep
from omni_toolbox.trajectories.waypoints import Waypoints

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
