"""How much of ISMC's improvement over the tuned PID a PID with its equivalent gains also gets.

Inside its boundary layer the ISMC is a linear PID (``AxisGains.equivalent_pid``).
For one metric (lower is better) and one axis, with values ``m_PID``,
``m_ISMC`` and ``m_eq`` of the tuned PID, the ISMC and the equivalent PID,
the *share* is ``(m_PID - m_eq) / (m_PID - m_ISMC)``. It only means something
when ISMC's improvement ``m_PID - m_ISMC`` is real, so :func:`compare` first
sorts a cell into one of the kinds of :data:`KINDS`, and gives a percentage
only for a share strictly between "none" and "all":

* a difference no larger than the metric's *resolution* is no difference:
  for errors, one encoder count of one wheel (:func:`pose_resolution`), the
  finest pose step the robot could measure (numerical noise of order 1e-12 m
  lies far below it); for settling times, one sample;
* ISMC must also beat the tuned PID by :data:`MATERIAL_IMPROVEMENT` of the PID's value;
* an equivalent PID better than ISMC (share above 1) or worse than the tuned
  PID (below 0) is said in words with the three values, not as a percentage:
  such a ratio of two small differences says little beyond its sign.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from omni_toolbox.app.results import EQUIVALENT_PID, ISMC_RUN, TUNED_PID
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.model import kinematics_matrix
from omni_toolbox.params import RobotParams

__all__ = [
    "KINDS",
    "MATERIAL_IMPROVEMENT",
    "NUMERICAL_ZERO",
    "Comparison",
    "advantage_from_gains",
    "compare",
    "pose_resolution",
]

MATERIAL_IMPROVEMENT = 0.05
"""ISMC must beat the tuned PID by this fraction of the PID's value for a share to be given."""
NUMERICAL_ZERO = 1e-9
"""Values below this (m, rad, s) count as zero: the integration floor."""

Kind = Literal["not_finite", "below_resolution", "not_better", "none", "part", "all", "beyond"]
KINDS: tuple[Kind, ...] = (
    "not_finite",
    "below_resolution",
    "not_better",
    "none",
    "part",
    "all",
    "beyond",
)
"""The kinds of :class:`Comparison`, in the order of the report's summary."""


def advantage_from_gains(
    values: Mapping[str, Sequence[float]], axis: int, *, floor: float = NUMERICAL_ZERO
) -> float | None:
    """Share of ISMC's improvement over the tuned PID that the equivalent PID also gets.

    ``values`` maps the runs ``TUNED_PID``, ``ISMC_RUN`` and ``EQUIVALENT_PID`` of
    :mod:`omni_toolbox.app.results` to one metric
    per axis (lower is better). The share is ``(m_pid - m_equivalent) /
    (m_pid - m_ismc)`` on ``axis``, unbounded. None when it would mean
    nothing: a value is not finite (a run that never settles), both PID and
    ISMC are below ``floor``, or ISMC is not better than the PID by at least
    :data:`MATERIAL_IMPROVEMENT` of the PID's value and by more than ``floor``.
    """
    pid, ismc, equivalent = (values[k][axis] for k in (TUNED_PID, ISMC_RUN, EQUIVALENT_PID))
    if not all(math.isfinite(v) for v in (pid, ismc, equivalent)):
        return None
    if max(abs(pid), abs(ismc)) < floor:
        return None
    gain = pid - ismc
    if not gain > max(MATERIAL_IMPROVEMENT * abs(pid), floor):
        return None
    return float((pid - equivalent) / gain)


@dataclass(frozen=True, slots=True)
class Comparison:
    """One cell: the three values, their kind (:data:`KINDS`) and the share where it applies."""

    kind: Kind
    pid: float
    ismc: float
    equivalent: float
    resolution: float
    share: float | None = None
    """``(m_PID - m_eq) / (m_PID - m_ISMC)``, for kinds ``"part"``, ``"none"``, ``"beyond"``."""

    def text(self, unit: str) -> str:
        """The cell as the report prints it; ``unit`` of the metric (``"m"``, ``"s"``, ...)."""
        values = (
            f"PID {self.pid:.3g}, ISMC {self.ismc:.3g}, equivalent {self.equivalent:.3g} {unit}"
        )
        if self.kind == "not_finite":
            return "n/a (a run never settles)"
        if self.kind == "below_resolution":
            return f"no difference (PID - ISMC within {self.resolution:.2g} {unit})"
        if self.kind == "not_better":
            return f"ISMC not better ({self.ismc:.3g} vs PID {self.pid:.3g} {unit})"
        if self.kind == "all":
            return f"all (equivalent = ISMC within {self.resolution:.2g} {unit})"
        if self.kind == "beyond":
            return f"all, and more: equivalent beats ISMC ({values})"
        if self.kind == "none":
            return f"none: equivalent not better than the tuned PID ({values})"
        assert self.share is not None
        return f"{100 * self.share:.0f} %"


def compare(values: Mapping[str, Sequence[float]], axis: int, *, resolution: float) -> Comparison:
    """Sort one cell into its kind (module docstring).

    Parameters
    ----------
    values : mapping
        The runs ``TUNED_PID``, ``ISMC_RUN``, ``EQUIVALENT_PID`` to one metric per axis,
        lower is better.
    axis : int
    resolution : float
        The smallest difference that counts, in the metric's unit; > 0.

    Raises
    ------
    ParameterError
        If ``resolution`` is not a positive number.
    """
    if not resolution > 0:
        raise ParameterError(f"resolution must be > 0, got {resolution!r}")
    pid, ismc, equivalent = (float(values[k][axis]) for k in (TUNED_PID, ISMC_RUN, EQUIVALENT_PID))

    def cell(kind: Kind, share: float | None = None) -> Comparison:
        return Comparison(kind, pid, ismc, equivalent, resolution, share)

    if not all(math.isfinite(v) for v in (pid, ismc, equivalent)):
        return cell("not_finite")
    gain = pid - ismc
    if abs(gain) <= resolution:
        return cell("below_resolution")
    if gain <= MATERIAL_IMPROVEMENT * abs(pid):
        return cell("not_better")
    if abs(equivalent - ismc) <= resolution:
        return cell("all", 1.0)
    share = (pid - equivalent) / gain
    if share > 1.0:
        return cell("beyond", share)
    if share <= 0.0 or abs(pid - equivalent) <= resolution:
        return cell("none", share)
    return cell("part", share)


def pose_resolution(robot: RobotParams) -> tuple[float, float, float]:
    """The pose step of one encoder count on one wheel, at ``theta = 0`` (m, m, rad).

    A count is ``2 pi / (4 encoder_ppr)`` of a wheel turn, ``q = 2 pi R_w / (4
    encoder_ppr)`` at the rim; through eq. (5) it moves the pose by ``q`` times a
    column of ``T(0)``. Per axis the largest such step over the wheels; x and y
    take the larger of the two, so that both get one value.
    """
    rim = 2.0 * math.pi * robot.wheel_radius / robot.counts_per_wheel_turn
    steps = rim * np.max(np.abs(kinematics_matrix(robot, 0.0)), axis=1)
    planar = float(max(steps[0], steps[1]))
    return planar, planar, float(steps[2])
