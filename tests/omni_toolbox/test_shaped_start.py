"""The shaped start: the join's closed form, its intersample bounds and the join time rule.

Oracles: SymPy differentiates the blend symbolically; dense sampling measures how far
the reference moves within a sample; the quintic's peaks are found numerically.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from design.intersample import intersample_bounds
from design.start import feedforward_peak, join_time, shaped_scenario, start_scenarios
from omni_toolbox.exceptions import ParameterTypeError, SpecError, TrajectoryError
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import scenario
from omni_toolbox.trajectories import (
    SMOOTHSTEP_PEAKS,
    Circle,
    Line,
    ShapedStart,
    Waypoints,
    smoothstep,
)

LINE = ShapedStart(Line(velocity=(0.16, 0.2, 0.0)), (0.0865, -0.1455, 0.1617), 0.7)
CIRCLE = ShapedStart(Circle(radius=0.2, angular_rate=0.5 * math.pi), (0.0319, -0.0865, 0.14), 0.8)
WAYPOINTS = ShapedStart(
    Waypoints(
        times=np.array([0.0, 1.0, 3.0]), poses=np.array([[0, 0, 0], [0.3, 0.2, 0.4], [0, 0, 0]])
    ),
    (0.1, -0.1, -0.2),
    0.5,
)


def test_the_blend_against_sympy() -> None:
    # P_ref = P + (1 - beta(t/T)) (c0 + c1 t) for the circle, differentiated by SymPy.
    t = sp.symbols("t", real=True)
    radius, rate, join = sp.Rational(1, 5), sp.pi / 2, sp.Rational(4, 5)
    path = [radius * sp.cos(rate * t), radius * sp.sin(rate * t), sp.Integer(0)]
    start = [sp.Rational(319, 10000), sp.Rational(-865, 10000), sp.Rational(14, 100)]
    u = t / join
    gap = 1 - (10 * u**3 - 15 * u**4 + 6 * u**5)
    c0 = [s - p.subs(t, 0) for s, p in zip(start, path, strict=True)]
    c1 = [-sp.diff(p, t).subs(t, 0) for p in path]
    reference = [p + gap * (a + b * t) for p, a, b in zip(path, c0, c1, strict=True)]
    shaped = ShapedStart(
        Circle(radius=0.2, angular_rate=0.5 * math.pi), (0.0319, -0.0865, 0.14), 0.8
    )
    times = np.array([0.0, 0.1, 0.37, 0.5, 0.79])
    ref = shaped.evaluate(times)
    for order, values in enumerate((ref.pose, ref.velocity, ref.acceleration)):
        exact = [sp.lambdify(t, sp.diff(r, t, order))(times) for r in reference]
        np.testing.assert_allclose(
            values, np.broadcast_to(np.array(exact, dtype=float).T, values.shape), atol=1e-13
        )


@pytest.mark.parametrize("shaped", [LINE, CIRCLE, WAYPOINTS], ids=["line", "circle", "waypoints"])
def test_it_starts_at_the_robot_at_rest_and_is_the_path_after_the_join(shaped: ShapedStart) -> None:
    start = shaped.evaluate(0.0)
    np.testing.assert_allclose(start.pose, shaped.start, atol=1e-15)
    np.testing.assert_allclose(start.velocity, 0.0, atol=1e-15)
    np.testing.assert_allclose(
        start.acceleration, shaped.path.evaluate(0.0).acceleration, atol=1e-15
    )
    after = np.linspace(shaped.join_time, shaped.join_time + 2.0, 50)
    for mine, path in zip(shaped.evaluate(after), shaped.path.evaluate(after), strict=True):
        np.testing.assert_array_equal(mine, path)
    # C2 at the join: the pose, velocity and acceleration meet the path's from below.
    near = shaped.evaluate(shaped.join_time - 1e-7)
    exact = shaped.path.evaluate(shaped.join_time - 1e-7)
    for mine, path, tolerance in zip(near, exact, (1e-15, 1e-12, 1e-5), strict=True):
        np.testing.assert_allclose(mine, path, atol=tolerance)


def test_the_heading_offset_is_wrapped() -> None:
    turned = ShapedStart(Line(velocity=(0.1, 0.0, 0.0)), (0.0, 0.0, 2 * math.pi + 0.1), 0.5)
    assert turned.offsets[0][2] == pytest.approx(0.1, abs=1e-12)


def test_smoothstep_and_its_peaks() -> None:
    u = np.linspace(0.0, 1.0, 200_001)
    beta, slope, curvature = smoothstep(u)
    assert beta[0] == 0.0 and beta[-1] == 1.0
    np.testing.assert_allclose(np.gradient(beta, u), slope, atol=1e-6)
    np.testing.assert_allclose(np.gradient(slope, u), curvature, atol=2e-4)  # one-sided at the ends
    third = 60.0 * (1.0 - 6.0 * u + 6.0 * u**2)
    measured = (1.0, np.max(np.abs(slope)), np.max(np.abs(curvature)), np.max(np.abs(third)))
    np.testing.assert_allclose(measured, SMOOTHSTEP_PEAKS, rtol=1e-9)


@pytest.mark.parametrize("shaped", [LINE, CIRCLE, WAYPOINTS], ids=["line", "circle", "waypoints"])
def test_intersample_bounds_hold_on_dense_sampling(shaped: ShapedStart) -> None:
    # |P''(t_k + tau) - P''(t_k)|, |P'(t_k + tau) - P'(t_k)| and |theta'| over each sample,
    # measured on 40 points per sample, never exceed the closed-form bounds; and they are
    # not loose by orders of magnitude during the join.
    sample = 0.01
    times = np.arange(0.0, 1.5, sample)
    bounds = intersample_bounds(shaped, times, sample)
    tau = np.linspace(0.0, sample, 41)
    ref = shaped.evaluate(times[:, None] + tau[None, :])
    held = shaped.evaluate(times)
    acceleration = np.max(np.abs(ref.acceleration - held.acceleration[:, None, :]), axis=1)
    velocity = np.max(np.abs(ref.velocity - held.velocity[:, None, :]), axis=1)
    yaw = np.max(np.abs(ref.velocity[..., 2]), axis=1)
    assert np.all(acceleration <= bounds.acceleration + 1e-12)
    assert np.all(velocity <= bounds.velocity + 1e-12)
    assert np.all(yaw <= bounds.yaw_rate + 1e-12)
    joining = times < shaped.join_time - sample
    assert np.max(bounds.velocity[joining, :2]) < 20 * np.max(velocity[joining, :2])


def test_the_join_time_rule_keeps_the_feedforward_within_half_the_limit() -> None:
    robot = RobotParams.default()
    for name in ("line", "circle"):
        case = scenario(name)
        join = join_time(robot, case)
        assert feedforward_peak(robot, shaped_scenario(case, join)) <= 0.5 * robot.voltage_limit
        # The grid step below it is too fast: the rule picks the shortest.
        assert feedforward_peak(robot, shaped_scenario(case, join / 1.1)) > 0.5 * 24.0
        assert 0.3 < join < 2.0


def test_start_scenarios_refuse_what_they_cannot_do() -> None:
    robot, cases = RobotParams.default(), (scenario("line"), scenario("circle"))
    assert start_scenarios(robot, cases, "step") == cases
    with pytest.raises(SpecError, match="start must be one of step, shaped, got 'ramp'"):
        start_scenarios(robot, cases, "ramp")
    with pytest.raises(SpecError, match="join_time applies to the shaped start only"):
        start_scenarios(robot, cases, "step", 0.5)
    with pytest.raises(SpecError, match=r"join_time \(3 values\): give one, or one per design"):
        start_scenarios(robot, cases, "shaped", (0.5, 0.6, 0.7))
    with pytest.raises(SpecError, match=r"join_time 5.0 on line: expected seconds in \(0, 4\]"):
        start_scenarios(robot, cases, "shaped", 5.0)
    shaped = start_scenarios(robot, cases, "shaped", (0.5, 0.6))
    assert [c.trajectory.join_time for c in shaped] == [0.5, 0.6]  # type: ignore[attr-defined]
    weak = RobotParams.default().__class__(**{**robot.to_dict(), "voltage_limit": 2.0})
    with pytest.raises(SpecError, match=r"the path alone needs .* a shaped start cannot help"):
        join_time(weak, scenario("circle"))


def test_shaped_start_validates_its_fields() -> None:
    with pytest.raises(TrajectoryError, match="join_time must be > 0 s, got -1"):
        ShapedStart(Line(velocity=(0.1, 0, 0)), (0, 0, 0), -1.0)
    with pytest.raises(ParameterTypeError, match=r"ShapedStart\.start must be a sequence of 3"):
        ShapedStart(Line(velocity=(0.1, 0, 0)), "abc", 1.0)  # type: ignore[arg-type]
    with pytest.raises(ParameterTypeError, match=r"ShapedStart\.path must be a Trajectory"):
        ShapedStart(3.0, (0, 0, 0), 1.0)  # type: ignore[arg-type]
