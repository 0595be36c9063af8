"""The start of a design scenario: the paper's step, or a shaped start that the design chooses.

The paper's scenarios start the robot 17-19 cm and 8-9 deg off the reference, at rest:
at ``t = 0`` the error is a step, and a PD of bandwidth ``omega_n`` asks about
``omega_n^2 |e(0)|`` of the drives in the first sample (at ``omega_n = 10``, twice what
the default robot's drives give). That is the **step** start (``start="step"``).

The **shaped** start (``start="shaped"``) gives the controller a reference that begins at
the robot's pose and velocity and joins the scenario's path C2 by a join time ``T_j``
(:class:`omni_toolbox.trajectories.ShapedStart`); after ``T_j`` it is the paper's path.
The error starts at 0 and the integral sliding surface at ``s_0 = 0``; what the drives
must deliver is the reference's own feedforward, which a longer join makes smaller.

The design chooses ``T_j`` (:func:`join_time`): the shortest on the grid
``JOIN_GRID_START * 1.1^k`` s whose reference needs, on the nominal robot, at most
:data:`JOIN_SHARE` of the voltage limit on every wheel at every time (the feedforward
``M(theta) (P'' - A_w(theta) P')`` of eq. (35)). The rest of the voltage is left for
what the certificate adds: the plants of the box, the loads and the feedback. The
certificate (:mod:`design.sampled`) then runs over the whole shaped reference, the join
included, from the robot's initial pose: it, not this rule, decides whether the design
is certified. When it does not, :func:`design.tune.tune` tries the longer joins of the
smaller shares :data:`JOIN_SHARES` (:func:`join_choices`) and keeps the first that
certifies.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from omni_toolbox import model
from omni_toolbox.exceptions import SpecError
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import Scenario
from omni_toolbox.trajectories import ShapedStart

__all__ = [
    "JOIN_GRID_START",
    "JOIN_SHARE",
    "JOIN_SHARES",
    "START_CHOICES",
    "Start",
    "feedforward_peak",
    "join_choices",
    "join_time",
    "shaped_scenario",
    "start_scenarios",
]

Start = Literal["step", "shaped"]
START_CHOICES: tuple[Start, Start] = ("step", "shaped")

JOIN_SHARE = 0.5
"""Most of the voltage limit the shaped reference's nominal feedforward may use."""

JOIN_SHARES = (JOIN_SHARE, 0.35, 0.25)
"""The shares tried in turn when the join of the first does not certify (longer joins)."""

JOIN_GRID_START = 0.05
"""Shortest join time tried, s; the grid grows by 10 % per step."""

_GRID_STEP = 1.1
_SAMPLE = 1e-3
"""Time step on which the feedforward is evaluated, s."""


def feedforward_peak(robot: RobotParams, scenario: Scenario, until: float | None = None) -> float:
    """``max |M(theta) (P'' - A_w(theta) P')|`` over wheels and times up to ``until``, V.

    The voltage the nominal robot needs to follow the scenario's reference exactly
    (eq. (35) with zero error), on a 1 ms grid from 0 to ``until`` (default the
    scenario's duration).
    """
    end = float(scenario.duration) if until is None else min(until, float(scenario.duration))
    times = np.arange(0.0, end + 0.5 * _SAMPLE, _SAMPLE)
    ref = scenario.trajectory.evaluate(times)
    heading = ref.pose[:, 2]
    damping, _ = model.dynamics_matrices(robot, heading)
    wanted = ref.acceleration - np.einsum("nij,nj->ni", damping, ref.velocity)
    volts = np.einsum("nwi,ni->nw", model.input_allocation(robot, heading), wanted)
    return float(np.max(np.abs(volts)))


def shaped_scenario(scenario: Scenario, join: float) -> Scenario:
    """``scenario`` with its reference from the robot's pose, at rest, joined by ``join`` s."""
    shaped = ShapedStart(scenario.trajectory, scenario.initial_pose, join)
    return dataclasses.replace(scenario, trajectory=shaped)


def join_time(robot: RobotParams, scenario: Scenario, share: float = JOIN_SHARE) -> float:
    """The join time the design chooses for ``scenario`` (module docstring), s.

    Raises
    ------
    SpecError
        When the path alone needs more than ``share`` of the voltage limit, or no join
        within half the scenario's duration is gentle enough.
    """
    limit = share * float(robot.voltage_limit)
    path = feedforward_peak(robot, scenario)
    if path > limit:
        raise SpecError(
            f"{scenario.name}: the path alone needs {path:.3g} V of feedforward, more than "
            f"{share:.0%} of the {robot.voltage_limit:g} V limit a shaped start leaves it; "
            "a shaped start cannot help"
        )
    longest = 0.5 * float(scenario.duration)
    join = JOIN_GRID_START
    while join <= longest:
        # After the join the reference is the path, already within the limit.
        if feedforward_peak(robot, shaped_scenario(scenario, join), until=join) <= limit:
            return float(join)
        join *= _GRID_STEP
    raise SpecError(
        f"{scenario.name}: no join within half the scenario ({longest:g} s) keeps the shaped "
        f"reference within {share:.0%} of the {robot.voltage_limit:g} V limit"
    )


def join_choices(robot: RobotParams, scenarios: Sequence[Scenario]) -> list[tuple[float, ...]]:
    """The join times of each share of :data:`JOIN_SHARES`, one per scenario, in turn.

    A share no join can meet is left out; when none can, the first share's error is raised.
    """
    choices, first = [], None
    for share in JOIN_SHARES:
        try:
            choices.append(tuple(join_time(robot, case, share) for case in scenarios))
        except SpecError as error:
            first = first or error
    if not choices:
        assert first is not None
        raise first
    return choices


def start_scenarios(
    robot: RobotParams,
    scenarios: Sequence[Scenario],
    start: str,
    join: float | Sequence[float] | None = None,
) -> tuple[Scenario, ...]:
    """The design scenarios as started by ``start``; ``join`` overrides the chosen join times.

    ``join`` is one time for every scenario or one per scenario (s); None: :func:`join_time`.
    """
    if start not in START_CHOICES:
        raise SpecError(f"start must be one of {', '.join(START_CHOICES)}, got {start!r}")
    if start == "step":
        if join is not None:
            raise SpecError("join_time applies to the shaped start only (start='shaped')")
        return tuple(scenarios)
    if join is None:
        joins = [join_time(robot, case) for case in scenarios]
    else:
        joins = (
            [float(join)] * len(scenarios)
            if isinstance(join, int | float)
            else [float(j) for j in join]
        )
        if len(joins) != len(scenarios):
            raise SpecError(
                f"join_time ({len(joins)} values): give one, or one per design scenario "
                f"({len(scenarios)})"
            )
    shaped = []
    for case, value in zip(scenarios, joins, strict=True):
        if not (math.isfinite(value) and 0.0 < value <= float(case.duration)):
            raise SpecError(
                f"join_time {value!r} on {case.name}: expected seconds in (0, "
                f"{case.duration:g}] (the scenario's duration)"
            )
        shaped.append(shaped_scenario(case, value))
    return tuple(shaped)
