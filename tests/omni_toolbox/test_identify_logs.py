"""The identification log format: round trip, and every bad log refused in one line (exit 2)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox.exceptions import LogError
from omni_toolbox.identify import check_excitation, read_log, read_profile, write_log
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
COUNTS = ROBOT.counts_per_wheel_turn


def _table(samples: int = 300) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(samples) * 1e-3
    voltage = np.column_stack([np.sin(7 * t), np.sin(11 * t + 1), np.cos(13 * t)]) * 3.0
    counts = np.column_stack([np.arange(samples) * k for k in (1, -2, 3)])
    return t, voltage, counts


def test_round_trip_counts_pose_currents(tmp_path: Path) -> None:
    t, voltage, counts = _table()
    pose = np.column_stack([t, -t, 0.5 * t])
    current = voltage / 7.1
    path = tmp_path / "log.csv"
    write_log(path, t, voltage, counts=counts, pose=pose, current=current)
    header = path.read_text().splitlines()[0]
    assert header == "t,u_1,u_2,u_3,count_1,count_2,count_3,x,y,theta,i_1,i_2,i_3"
    log = read_log(path, n_wheels=3, counts_per_turn=COUNTS)
    np.testing.assert_allclose(log.t, t)
    np.testing.assert_allclose(log.voltage, voltage, rtol=1e-8)
    # counts -> radians: 2 pi per 4 * encoder_ppr counts
    np.testing.assert_allclose(log.wheel_angle, counts * 2 * math.pi / 2000)
    np.testing.assert_allclose(log.pose, pose, rtol=1e-10)
    np.testing.assert_allclose(log.current, current, rtol=1e-8)
    assert log.counts_per_turn == 2000
    assert log.sample_time == pytest.approx(1e-3)


def test_profile_needs_only_t_and_voltages(tmp_path: Path) -> None:
    t, voltage, _ = _table(5)
    path = tmp_path / "excite.csv"
    write_log(path, t, voltage)
    profile = read_profile(path, n_wheels=3)
    assert profile.wheel_angle is None
    np.testing.assert_allclose(profile.voltage, voltage, rtol=1e-8)


def _write(tmp_path: Path, header: str, rows: list[list[float]] | np.ndarray) -> Path:
    path = tmp_path / "bad.csv"
    body = "\n".join(",".join(f"{v:.9g}" for v in row) for row in rows)
    path.write_text(header + "\n" + body + "\n")
    return path


def _good_rows(samples: int = 300) -> np.ndarray:
    t, voltage, counts = _table(samples)
    return np.column_stack([t, voltage, counts])


HEADER = "t,u_1,u_2,u_3,count_1,count_2,count_3"


@pytest.mark.parametrize(
    ("header", "edit", "message"),
    [
        ("t,u_1,u_2,u_3,count_1,count_2,count_2", None, "duplicate column 'count_2'"),
        ("t,u_1,u_2,u_4,count_1,count_2,count_3", None, "missing column 'u_3'"),
        ("time,u_1,u_2,u_3,count_1,count_2,count_3", None, "unknown column 'time'"),
        ("t,u_1,u_2,u_3,phi_1,phi_2,phi_4", None, "missing column 'phi_3'"),
        (HEADER, "nan", "column 'u_2' row 6: 'nan' is not a finite number"),
        (HEADER, "backwards", "column 't' is not strictly increasing (row 11)"),
        (HEADER, "jitter", "column 't' is not uniform within 1 %"),
        (HEADER, "short", "too short: 50 samples, need at least 200"),
        (HEADER, "fraction", "count_i columns must hold whole numbers"),
    ],
)
def test_bad_logs_are_named(tmp_path: Path, header: str, edit: str | None, message: str) -> None:
    rows = _good_rows()
    if edit == "nan":
        rows[5, 2] = math.nan
    elif edit == "backwards":
        rows[10, 0] = rows[9, 0]
    elif edit == "jitter":
        rows[100:, 0] += 2e-5  # one step 2 % long
    elif edit == "short":
        rows = rows[:50]
    elif edit == "fraction":
        rows[3, 4] = 0.5
    path = _write(tmp_path, header, rows)
    with pytest.raises(LogError, match=None) as error:
        read_log(path, n_wheels=3, counts_per_turn=COUNTS)
    assert message in str(error.value)
    assert str(path) in str(error.value)


def test_wheel_count_must_match_robot(tmp_path: Path) -> None:
    path = _write(tmp_path, HEADER, _good_rows())
    with pytest.raises(
        LogError, match=r"3 wheel voltage columns u_1\.\.u_3, the robot has 4 wheels"
    ):
        read_log(path, n_wheels=4, counts_per_turn=COUNTS)


def test_half_a_pose_and_both_angle_kinds_are_refused(tmp_path: Path) -> None:
    rows = np.column_stack([_good_rows(), np.zeros((300, 2))])
    path = _write(tmp_path, HEADER + ",x,y", rows)
    with pytest.raises(LogError, match="pose column 'theta' missing"):
        read_log(path, n_wheels=3, counts_per_turn=COUNTS)
    rows = np.column_stack([_good_rows(), np.zeros((300, 3))])
    path = _write(tmp_path, HEADER + ",phi_1,phi_2,phi_3", rows)
    with pytest.raises(LogError, match="both count_i and phi_i"):
        read_log(path, n_wheels=3, counts_per_turn=COUNTS)


def test_unexcited_axes_are_named() -> None:
    t, voltage, counts = _table()
    from omni_toolbox.identify import Log

    # Voltages summing to zero at every sample: no moment, so theta is not excited.
    balanced = voltage - voltage.mean(axis=1, keepdims=True)
    log = Log("run.csv", t, balanced, wheel_angle=counts * 1e-2)
    with pytest.raises(
        LogError, match=r"run\.csv: theta not excited: inertia cannot be identified"
    ):
        check_excitation([log], ROBOT)
    # The same voltage on every wheel: pure rotation, neither x nor y is driven.
    spin = np.repeat(voltage[:, :1], 3, axis=1)
    with pytest.raises(LogError, match="x and y not excited"):
        check_excitation([Log("spin.csv", t, spin, wheel_angle=counts * 1e-2)], ROBOT)
    check_excitation([Log("ok.csv", t, voltage, wheel_angle=counts * 1e-2)], ROBOT)


def test_cli_bad_log_exits_2_with_one_line(tmp_path: Path) -> None:
    rows = _good_rows()
    rows[7, 1] = math.nan
    path = _write(tmp_path, HEADER, rows)
    result = subprocess.run(
        [sys.executable, "-m", "omni_toolbox", "identify", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1
    assert "column 'u_1' row 8" in result.stderr
    assert "Traceback" not in result.stderr


def test_byte_order_mark_is_read(tmp_path: Path) -> None:
    path = _write(tmp_path, HEADER, _good_rows())
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())  # as Excel saves "CSV UTF-8"
    log = read_log(path, n_wheels=3, counts_per_turn=COUNTS)
    np.testing.assert_allclose(log.t, _good_rows()[:, 0])


@pytest.mark.parametrize(
    ("header", "message"),
    [
        ("t,u_1,u_2,u_3,count_1,count_2,count_3,u_01", "column 'u_01': wheel 1 is 'u_1'"),
        ("t,u_01,u_2,u_3,count_1,count_2,count_3", "column 'u_01': wheel 1 is 'u_1'"),
        ("t,u_1,u_2,u_3,count_1,count_2,count_03", "column 'count_03'"),
    ],
)
def test_wheel_numbers_are_unique(tmp_path: Path, header: str, message: str) -> None:
    rows = _good_rows()
    if header.count(",") == 7:
        rows = np.column_stack([rows, rows[:, 1]])
    path = _write(tmp_path, header, rows)
    with pytest.raises(LogError) as error:
        read_log(path, n_wheels=3, counts_per_turn=COUNTS)
    assert message in str(error.value) and "without leading zeros" in str(error.value)


@pytest.mark.parametrize(
    ("step", "shown"),
    [(1000.0, "1000 s"), (1.0, "1 s"), (0.3, "0.3 s"), (0.051, "0.051 s"), (5e-5, "5e-05 s")],
)
def test_sample_time_outside_range_is_refused(tmp_path: Path, step: float, shown: str) -> None:
    """Microseconds or milliseconds in ``t``, and logs slower than 20 Hz, refused in one line."""
    rows = _good_rows()
    rows[:, 0] = np.arange(len(rows)) * step
    path = _write(tmp_path, HEADER, rows)
    with pytest.raises(LogError) as error:
        read_log(path, n_wheels=3, counts_per_turn=COUNTS)
    assert f"column 't': sample time {shown}, expected 0.0001 to 0.05 s" in str(error.value)
    result = subprocess.run(
        [sys.executable, "-m", "omni_toolbox", "identify", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2 and result.stderr.count("\n") == 1, result.stderr
    assert "Traceback" not in result.stderr and "sample time" in result.stderr


def test_sample_time_edges_are_read(tmp_path: Path) -> None:
    for step in (1e-4, 5e-2):
        rows = _good_rows()
        rows[:, 0] = np.arange(len(rows)) * step
        log = read_log(_write(tmp_path, HEADER, rows), n_wheels=3, counts_per_turn=COUNTS)
        assert log.sample_time == pytest.approx(step)
