"""Reference trajectories: the paper's paths, derivatives, splines and CSV errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox.exceptions import (
    InputFileError,
    ParameterError,
    ParameterTypeError,
    TrajectoryError,
)
from omni_toolbox.scenarios import SCENARIOS, scenario
from omni_toolbox.trajectories import (
    Circle,
    ConstantPose,
    FigureEight,
    Line,
    Trajectory,
    Waypoints,
    reference_matrix,
)

TIMES = np.linspace(0.05, 3.95, 40)
WAYPOINTS = Waypoints(
    times=np.array([0.0, 1.0, 2.5, 4.0]),
    poses=np.array([[0.0, 0.0, 0.0], [0.3, 0.1, 0.2], [0.5, -0.2, 0.5], [0.2, 0.0, 0.0]]),
)
ALL = [
    Line(velocity=(0.16, 0.2, 0.05), start=(1.0, 2.0, 0.1)),
    Circle(radius=0.2, angular_rate=math.pi / 2, center=(0.1, -0.1), phase=0.3, heading=0.2),
    FigureEight(amplitude=0.4, angular_rate=1.3, center=(0.2, 0.0), heading=-0.1),
    ConstantPose(pose=(0.5, -0.5, 1.0)),
    WAYPOINTS,
]


def test_paper_line() -> None:
    ref = SCENARIOS["line"].trajectory.evaluate(np.array([0.0, 2.0]))
    np.testing.assert_allclose(ref.pose, [[0, 0, 0], [0.32, 0.4, 0]])
    np.testing.assert_allclose(ref.velocity, [[0.16, 0.2, 0]] * 2)
    np.testing.assert_allclose(ref.acceleration, 0)


def test_paper_circle() -> None:
    t = np.array([0.0, 1.0, 4.0])
    ref = SCENARIOS["circle"].trajectory.evaluate(t)
    np.testing.assert_allclose(ref.pose[:, 0], 0.2 * np.cos(0.5 * np.pi * t), atol=1e-15)
    np.testing.assert_allclose(ref.pose[:, 1], 0.2 * np.sin(0.5 * np.pi * t), atol=1e-15)
    np.testing.assert_allclose(ref.velocity[0], [0, 0.2 * 0.5 * np.pi, 0], atol=1e-15)
    np.testing.assert_allclose(ref.acceleration[0], [-0.2 * (0.5 * np.pi) ** 2, 0, 0], atol=1e-15)


def test_paper_initial_poses() -> None:
    assert SCENARIOS["line"].initial_pose == pytest.approx((0.0865, -0.1455, math.radians(9.263)))
    assert SCENARIOS["circle"].initial_pose == pytest.approx((0.0319, -0.0865, math.radians(8.125)))
    assert scenario("line").duration == 4.0
    with pytest.raises(InputFileError, match="scenario must be one of line, circle, got 'square'"):
        scenario("square")


@pytest.mark.parametrize("trajectory", ALL, ids=lambda t: type(t).__name__)
def test_derivatives_match_central_differences(trajectory: Trajectory) -> None:
    h = 1e-5
    ref = trajectory.evaluate(TIMES)
    forward, backward = trajectory.evaluate(TIMES + h), trajectory.evaluate(TIMES - h)
    np.testing.assert_allclose(ref.velocity, (forward.pose - backward.pose) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(
        ref.acceleration, (forward.velocity - backward.velocity) / (2 * h), atol=1e-5
    )


@pytest.mark.parametrize("trajectory", ALL, ids=lambda t: type(t).__name__)
def test_shapes_and_reference_matrix(trajectory: Trajectory) -> None:
    grid = np.zeros((2, 5))
    ref = trajectory.evaluate(grid)
    assert ref.pose.shape == ref.velocity.shape == ref.acceleration.shape == (2, 5, 3)
    assert trajectory.evaluate(1.0).pose.shape == (3,)
    stacked = reference_matrix(trajectory, TIMES)
    assert stacked.shape == (TIMES.size, 9)
    np.testing.assert_array_equal(stacked[:, 3:6], trajectory.evaluate(TIMES).velocity)


def test_figure_eight_closes() -> None:
    eight = FigureEight(amplitude=0.4, angular_rate=1.0)
    np.testing.assert_allclose(eight.evaluate(2 * np.pi).pose, eight.evaluate(0.0).pose, atol=1e-12)


def test_waypoints_interpolate_and_are_c2() -> None:
    ref = WAYPOINTS.evaluate(WAYPOINTS.times)
    np.testing.assert_allclose(ref.pose, WAYPOINTS.poses, atol=1e-14)
    np.testing.assert_allclose(ref.velocity[[0, -1]], 0, atol=1e-14)  # clamped ends
    eps = 1e-9
    for knot in WAYPOINTS.times[1:-1]:
        left, right = WAYPOINTS.evaluate(knot - eps), WAYPOINTS.evaluate(knot + eps)
        np.testing.assert_allclose(left.acceleration, right.acceleration, atol=1e-6)


def test_waypoints_hold_outside_their_range() -> None:
    ref = WAYPOINTS.evaluate(np.array([-1.0, 9.0]))
    np.testing.assert_allclose(ref.pose, WAYPOINTS.poses[[0, -1]])
    np.testing.assert_array_equal(ref.velocity, 0)
    np.testing.assert_array_equal(ref.acceleration, 0)


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "waypoints.csv"
    path.write_text(text)
    return path


def test_csv_round_trip(tmp_path: Path) -> None:
    path = write(tmp_path, "t,x,y,theta\n0,0,0,0\n1,0.3,0.1,0.2\n2.5,0.5,-0.2,0.5\n4,0.2,0,0\n")
    loaded = Waypoints.from_csv(path)
    np.testing.assert_array_equal(loaded.times, WAYPOINTS.times)
    np.testing.assert_array_equal(loaded.poses, WAYPOINTS.poses)


def test_csv_columns_in_any_order_with_extras(tmp_path: Path) -> None:
    path = write(tmp_path, "theta, note ,x,y,t\n0,a,0,0,0\n1,b,2,3,1\n")
    loaded = Waypoints.from_csv(path)
    np.testing.assert_array_equal(loaded.poses[1], [2, 3, 1])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,x,y\n0,0,0\n1,1,1\n", r"missing column 'theta'"),
        ("t,x,y,theta\n0,0,0,0\n0,1,1,1\n", r"waypoints\.csv:3: t = 0 must be greater"),
        ("t,x,y,theta\n0,0,0,0\n1,nan,1,1\n", r"waypoints\.csv:3: column 'x' must be a decimal"),
        ("t,x,y,theta\n0,0,0,0\n1,1,abc,1\n", r"waypoints\.csv:3: column 'y' must be a decimal"),
        ("t,x,y,theta\n0,0,0,0\n1,1,1\n", r"waypoints\.csv:3: column 'theta' must be a decimal"),
        ("t,x,y,theta\n0,0,0,0\n1_000,1,1,0\n", r"csv:3: column 't' must be a decimal .*'1_000'"),
        ("t,x,y,theta\n0,0,0,0\n1,inf,1,0\n", r"csv:3: column 'x' must be a decimal .*'inf'"),
        ("t;x;y;theta\n0;0;0;0\n1;1;1;0\n", r"got t;x;y;theta; the file is not comma-separated"),
        ("t\tx\ty\ttheta\n0\t0\t0\t0\n", r"not comma-separated \(tabs or semicolons\)"),
        ("t,x,y,theta\n0,0,0,0\n", r"need at least 2 waypoints, got 1"),
        ("", r"missing column 't'"),
    ],
)
def test_malformed_csv_names_the_row(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(InputFileError, match=message):
        Waypoints.from_csv(write(tmp_path, text))


def test_missing_csv(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="waypoint file not found"):
        Waypoints.from_csv(tmp_path / "absent.csv")


def test_waypoints_validate_arrays() -> None:
    with pytest.raises(TrajectoryError, match=r"waypoint 1: t = 0\.0 must be greater"):
        Waypoints(times=np.array([0.0, 0.0]), poses=np.zeros((2, 3)))
    with pytest.raises(TrajectoryError, match=r"must have shape \(2, 3\)"):
        Waypoints(times=np.array([0.0, 1.0]), poses=np.zeros((2, 2)))


def test_csv_that_is_a_directory_or_binary(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="waypoint file is a directory"):
        Waypoints.from_csv(tmp_path)
    path = tmp_path / "w.csv"
    path.write_bytes(b"t,x,y,theta\n\xff\xfe\n")
    with pytest.raises(InputFileError, match="not UTF-8"):
        Waypoints.from_csv(path)


@pytest.mark.parametrize(
    ("build", "error", "message"),
    [
        (
            lambda: Line(velocity=(math.nan, 0.2, 0.0)),
            TrajectoryError,
            r"Line\.velocity\[0\] must be finite",
        ),
        (
            lambda: Line(velocity=(0.1, 0.2, 0.0), start=(0.0, math.inf, 0.0)),
            TrajectoryError,
            r"Line\.start\[1\] must be finite",
        ),
        (
            lambda: Line(velocity=(None, 0.2, 0.0)),
            ParameterTypeError,
            r"Line\.velocity\[0\] must be a real number, got None",
        ),
        (
            lambda: Line(velocity=("0.3", 0.2, 0.0)),
            ParameterTypeError,
            r"Line\.velocity\[0\] must be a real number, got '0\.3'",
        ),
        (
            lambda: Line(velocity=(0.1, 0.2)),
            TrajectoryError,
            r"Line\.velocity must hold 3 numbers, got 2",
        ),
        (
            lambda: Line(velocity="0.1,0.2,0"),
            ParameterTypeError,
            r"Line\.velocity must be a sequence of 3",
        ),
        (
            lambda: Circle(radius=math.nan, angular_rate=1.0),
            TrajectoryError,
            r"Circle\.radius must be finite",
        ),
        (
            lambda: Circle(radius=0.2, angular_rate="1"),
            ParameterTypeError,
            r"Circle\.angular_rate must be a real number",
        ),
        (
            lambda: Circle(radius=0.2, angular_rate=1.0, center=(0.0, None)),
            ParameterTypeError,
            r"Circle\.center\[1\]",
        ),
        (
            lambda: Circle(radius=0.2, angular_rate=1.0, heading=True),
            ParameterTypeError,
            r"Circle\.heading must be a real number",
        ),
        (
            lambda: FigureEight(amplitude=10**400, angular_rate=1.0),
            TrajectoryError,
            r"FigureEight\.amplitude must be finite, got an integer of 401 digits",
        ),
        (
            lambda: ConstantPose(pose=(0.0, 0.0, math.nan)),
            TrajectoryError,
            r"ConstantPose\.pose\[2\] must be finite",
        ),
        (
            lambda: Waypoints(times=[0.0, "1"], poses=np.zeros((2, 3))),
            ParameterTypeError,
            r"Waypoints\.times must be an array of real numbers",
        ),
        (lambda: Waypoints(times=None, poses=None), ParameterTypeError, r"Waypoints\.times"),
        (
            lambda: Waypoints(times=[0.0, 1.0], poses=[[0, 0, 0], [1, None, 1]]),
            ParameterTypeError,
            r"Waypoints\.poses",
        ),
        (
            lambda: Waypoints(times=[0.0, 1.0], poses=[[0, 0, 0], [1, math.nan, 1]]),
            TrajectoryError,
            r"waypoint 1: t, x, y, theta must be finite",
        ),
    ],
)
def test_bad_trajectory_values_are_refused_naming_the_argument(build, error, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error, match=message):
        build()
    assert issubclass(error, ParameterError | ParameterTypeError)


def test_numpy_scalars_are_accepted_like_python_numbers() -> None:
    line = Line(velocity=np.array([0.16, 0.2, 0.0]), start=(np.float32(1.0), np.int64(2), 0))
    assert line == Line(velocity=(0.16, 0.2, 0.0), start=(1.0, 2.0, 0.0))
    assert all(type(v) is float for v in (*line.velocity, *line.start))
    circle = Circle(radius=np.float64(0.2), angular_rate=np.int32(1), center=np.zeros(2))
    np.testing.assert_array_equal(
        reference_matrix(circle, TIMES),
        reference_matrix(Circle(radius=0.2, angular_rate=1.0), TIMES),
    )


def test_a_trajectory_that_turns_non_finite_is_refused_at_the_first_bad_sample() -> None:
    class Breaks:
        def evaluate(self, t: np.ndarray):  # type: ignore[no-untyped-def]
            ref = Line(velocity=(0.1, 0.0, 0.0)).evaluate(t)
            pose = ref.pose.copy()
            pose[np.asarray(t) > 1.0, 1] = math.nan
            return type(ref)(pose, ref.velocity, ref.acceleration)

    with pytest.raises(TrajectoryError, match=r"Breaks gives y_des = nan at t = 1\.001 s"):
        reference_matrix(Breaks(), np.arange(2000) * 1e-3)


def test_csv_with_a_utf8_bom_is_read(tmp_path: Path) -> None:
    path = tmp_path / "bom.csv"
    path.write_bytes("t,x,y,theta\n0,0,0,0\n1,0.5,0.2,0.1\n".encode("utf-8-sig"))
    waypoints = Waypoints.from_csv(path)
    np.testing.assert_array_equal(waypoints.times, [0.0, 1.0])
    np.testing.assert_array_equal(waypoints.poses[1], [0.5, 0.2, 0.1])


@pytest.mark.parametrize("header", ["t,x,y,theta,t", "t,x,x,y,theta", "theta,t,x,y,theta"])
def test_csv_with_a_repeated_column_is_refused(tmp_path: Path, header: str) -> None:
    repeated = next(name for name in header.split(",") if header.split(",").count(name) > 1)
    row = ",".join(["0"] * len(header.split(",")))
    path = write(tmp_path, f"{header}\n{row}\n{row.replace('0', '1')}\n")
    with pytest.raises(InputFileError, match=rf"column '{repeated}' appears 2 times in the header"):
        Waypoints.from_csv(path)
