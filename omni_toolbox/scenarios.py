"""The paper's two test scenarios (Section VI): reference, initial pose and duration.

The initial poses are the literal values of the text extraction; the signs of
``x`` and ``theta`` (line) and of the circle's values were lost in extraction
and are taken as printed (see ``docs/paper_equations.md``). The robot starts
at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from omni_toolbox.exceptions import InputFileError
from omni_toolbox.trajectories import Circle, Line, Trajectory

__all__ = ["SCENARIOS", "Scenario", "ScenarioName", "scenario"]

ScenarioName = Literal["line", "circle"]


@dataclass(frozen=True, slots=True)
class Scenario:
    """A reference trajectory with the robot's initial pose (at rest) and a duration."""

    name: str
    trajectory: Trajectory
    initial_pose: tuple[float, float, float]
    """``[x, y, theta]`` at ``t = 0`` in m, m, rad; the initial velocity is zero."""
    duration: float
    """s."""


SCENARIOS: dict[str, Scenario] = {
    "line": Scenario(
        name="line",
        trajectory=Line(velocity=(0.16, 0.2, 0.0)),
        initial_pose=(0.0865, -0.1455, math.radians(9.263)),
        duration=4.0,
    ),
    "circle": Scenario(
        name="circle",
        trajectory=Circle(radius=0.2, angular_rate=0.5 * math.pi),
        initial_pose=(0.0319, -0.0865, math.radians(8.125)),
        duration=4.0,
    ),
}
"""The paper's straight line and circle (Section VI, Figs. 4-7)."""


def scenario(name: str) -> Scenario:
    """The scenario called ``name`` (``"line"`` or ``"circle"``)."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise InputFileError(
            f"scenario must be one of {', '.join(SCENARIOS)}, got {name!r}"
        ) from None
