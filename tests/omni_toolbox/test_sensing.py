"""Encoder quantisation, wheel odometry and the velocity estimates."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from omni_toolbox import model
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.params import RobotParams
from omni_toolbox.sensing import (
    EncoderSensing,
    IdealSensing,
    initial_sensor_state,
    measure_expression,
    sensing_parameters,
    sensor_state_size,
)

ROBOT = RobotParams.default()
T_S = 1e-3


def _sensor(sensing: EncoderSensing) -> ca.Function:
    n = ROBOT.n_wheels
    state = ca.SX.sym("z", sensor_state_size(sensing, n))
    pose, velocity, phi = ca.SX.sym("pose", 3), ca.SX.sym("v", 3), ca.SX.sym("phi", n)
    p = ca.DM(sensing_parameters(sensing, ROBOT, T_S))

    def nominal(theta, v, u):  # a double integrator: no damping, no input
        return ca.SX.zeros(3)

    outputs = measure_expression(
        sensing, ROBOT.wheel_angles, state, pose, velocity, phi, p, nominal
    )
    return ca.Function("sense", [state, pose, velocity, phi], list(outputs))


def _drive(sensing: EncoderSensing, velocity: np.ndarray, steps: int):
    """Move at a constant world velocity with a constant yaw rate; integrate exactly."""
    sensor = _sensor(sensing)
    pose0 = np.array([0.1, -0.2, 0.3])
    state = initial_sensor_state(sensing, pose0, 3)[0]
    phi = np.zeros(3)
    truth = pose0.copy()
    measured, estimates, poses = [], [], []
    for _ in range(steps):
        pose_m, velocity_m, state = (
            np.asarray(v).ravel() for v in sensor(state, truth, velocity, phi)
        )
        measured.append(pose_m)
        estimates.append(velocity_m)
        poses.append(truth.copy())
        # Exact wheel angles along the motion (fine sub-steps of eq. (5)).
        for _ in range(5):
            phi = phi + (T_S / 5) * model.wheel_speeds(ROBOT, truth[2], velocity)
            truth = truth + (T_S / 5) * velocity
    return np.array(poses), np.array(measured), np.array(estimates)


def test_odometry_stays_within_a_few_counts_of_the_truth() -> None:
    velocity = np.array([0.2, -0.1, 0.5])
    poses, measured, _ = _drive(EncoderSensing(), velocity, 600)
    count = 2 * math.pi / ROBOT.counts_per_wheel_turn * ROBOT.wheel_radius  # rim travel per count
    np.testing.assert_allclose(measured[0], poses[0])  # starts at the known pose
    assert np.max(np.abs(measured[:, :2] - poses[:, :2])) < 3 * count
    assert np.max(np.abs(measured[:, 2] - poses[:, 2])) < 3 * count / ROBOT.body_radius
    # Quantised: the heading moves by whole multiples of R_w q / (3 L), q = one count.
    quantum = (
        ROBOT.wheel_radius * 2 * math.pi / ROBOT.counts_per_wheel_turn / (3 * ROBOT.body_radius)
    )
    ticks = np.diff(measured[:, 2]) / quantum
    np.testing.assert_allclose(ticks, np.round(ticks), atol=1e-6)
    assert np.any(np.round(ticks) != np.round(ticks[0]))


@pytest.mark.parametrize("mode", ["filter", "observer"])
def test_velocity_estimate_converges_to_the_true_velocity(mode: str) -> None:
    velocity = np.array([0.2, -0.1, 0.5])
    _, _, estimates = _drive(EncoderSensing(cutoff_hz=10.0, velocity=mode), velocity, 800)  # type: ignore[arg-type]
    late = estimates[-400:].mean(axis=0)
    np.testing.assert_allclose(late, velocity, atol=0.01)
    assert np.all(estimates[0] == 0.0)  # starts at rest


def test_observer_gains_place_both_poles_at_a() -> None:
    sensing = EncoderSensing(cutoff_hz=15.0, velocity="observer")
    _, _, _, _, _, l_1, l_2 = sensing_parameters(sensing, ROBOT, T_S)
    a = math.exp(-2 * math.pi * 15.0 * T_S)
    error = np.array([[1 - l_1, (1 - l_1) * T_S], [-l_2 / T_S, 1 - l_2]])
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(error).real), [a, a], atol=1e-6)


def test_ideal_sensing_has_no_state_and_bad_options_fail() -> None:
    assert sensor_state_size(IdealSensing(), 3) == 0
    assert initial_sensor_state(IdealSensing(), np.zeros(3), 3).shape == (1, 0)
    with pytest.raises(ParameterError, match="cutoff_hz must be a finite number > 0 Hz"):
        EncoderSensing(cutoff_hz=0.0)
    with pytest.raises(ParameterError, match="velocity must be 'filter' or 'observer'"):
        EncoderSensing(velocity="kalman")  # type: ignore[arg-type]


def _run_encoder(sensing, robot, velocity, steps, t_s, heading=0.0):  # type: ignore[no-untyped-def]
    """Step measure_expression along a constant world velocity; return poses and velocities."""
    import casadi as ca

    from omni_toolbox import model
    from omni_toolbox.sensing import initial_sensor_state, measure_expression, sensing_parameters

    n = robot.n_wheels
    size = 2 * n + 9
    x_s, pose, vel, phi = (
        ca.SX.sym("s", size),
        ca.SX.sym("p", 3),
        ca.SX.sym("v", 3),
        ca.SX.sym("w", n),
    )
    p = ca.SX.sym("q", 7)

    def no_acceleration(theta, v, u):  # type: ignore[no-untyped-def]
        return ca.SX.zeros(3)  # a double integrator: the observer's poles sit exactly at a

    out = measure_expression(sensing, robot.wheel_angles, x_s, pose, vel, phi, p, no_acceleration)
    step = ca.Function("measure", [x_s, pose, vel, phi, p], list(out))
    params = sensing_parameters(sensing, robot, t_s)
    start = np.array([0.1, -0.2, heading])
    state = initial_sensor_state(sensing, start, n)[0]
    velocity = np.asarray(velocity, dtype=float)
    omega = model.wheel_speeds(robot, heading, velocity) if velocity[2] == 0 else None
    assert omega is not None  # constant heading keeps the wheel speeds constant
    poses, velocities = [], []
    for k in range(steps):
        t = k * t_s
        true_pose = start + velocity * t
        measured_pose, measured_velocity, state = step(
            state, true_pose, velocity, omega * t, params
        )
        state = np.asarray(state).ravel()
        poses.append(np.asarray(measured_pose).ravel())
        velocities.append(np.asarray(measured_velocity).ravel())
    return start, np.array(poses), np.array(velocities)


def test_odometry_follows_a_straight_run_at_an_angle() -> None:
    # Fine encoders: the odometry must track the true pose, heading 0.7 rad included.
    import dataclasses

    robot = dataclasses.replace(RobotParams.default(), encoder_ppr=1_000_000)
    velocity = np.array([0.3, -0.1, 0.0])
    start, poses, _ = _run_encoder(EncoderSensing(), robot, velocity, 500, 1e-3, heading=0.7)
    start = np.array([0.1, -0.2, 0.7])
    expected = start + velocity * (np.arange(500) * 1e-3)[:, None]
    np.testing.assert_allclose(poses, expected, atol=1e-6)


def test_observer_velocity_error_decays_with_both_poles_at_a() -> None:
    # With a double-integrator model and fine encoders the estimate error obeys
    # e_{k+1} = M e_k, M = [[1 - l_1, (1 - l_1) T_s], [-l_2 / T_s, 1 - l_2]],
    # l_1 = 1 - a^2, l_2 = (1 - a)^2: a double eigenvalue at a = exp(-2 pi f_c T_s).
    import dataclasses

    t_s, cutoff = 1e-3, 20.0
    robot = dataclasses.replace(RobotParams.default(), encoder_ppr=1_000_000_000)
    sensing = EncoderSensing(cutoff_hz=cutoff, velocity="observer")
    speed = 0.4
    _, _, velocities = _run_encoder(sensing, robot, [speed, 0.0, 0.0], 120, t_s)
    a = math.exp(-2 * math.pi * cutoff * t_s)
    l_1, l_2 = 1 - a * a, (1 - a) ** 2
    transition = np.array([[1 - l_1, (1 - l_1) * t_s], [-l_2 / t_s, 1 - l_2]])
    np.testing.assert_allclose(np.linalg.eigvals(transition), [a, a], rtol=1e-6)
    error = np.array([0.0, speed])  # the estimate starts at rest, the robot moves
    expected = []
    for _ in range(120):
        expected.append(speed - error[1])
        error = transition @ error
    np.testing.assert_allclose(velocities[:, 0], expected, atol=1e-6)


def test_odometry_integrates_an_arc_at_the_midpoint_heading() -> None:
    # A constant body twist turns the robot on a circle with constant wheel speeds.
    # Rotating each step at its start heading instead of its midpoint lags the
    # heading by w T_s / 2 and drifts ~1e-4 m in 0.5 s; the midpoint rule stays ~1e-8.
    import dataclasses

    import casadi as ca

    from omni_toolbox.sensing import initial_sensor_state, measure_expression, sensing_parameters

    robot = dataclasses.replace(RobotParams.default(), encoder_ppr=1_000_000_000)
    sensing, t_s, steps = EncoderSensing(), 1e-3, 500
    n = robot.n_wheels
    x_s, pose, vel, phi = (
        ca.SX.sym(k, m) for k, m in (("s", 2 * n + 9), ("p", 3), ("v", 3), ("w", n))
    )
    p = ca.SX.sym("q", 7)
    out = measure_expression(sensing, robot.wheel_angles, x_s, pose, vel, phi, p, None)
    step = ca.Function("measure", [x_s, pose, vel, phi, p], list(out))
    params = sensing_parameters(sensing, robot, t_s)
    speed, turn, start = 0.3, 2.0, np.array([0.1, -0.2, 0.4])
    rim = model.wheel_matrix(robot).T @ np.array([speed, 0.0, turn])  # body twist -> rim speeds
    state = initial_sensor_state(sensing, start, n)[0]
    worst = 0.0
    for k in range(steps):
        t = k * t_s
        theta = start[2] + turn * t
        true_pose = start + np.array(
            [
                speed / turn * (math.sin(theta) - math.sin(start[2])),
                -speed / turn * (math.cos(theta) - math.cos(start[2])),
                turn * t,
            ]
        )
        measured, _, state = step(
            state, true_pose, np.zeros(3), rim * t / robot.wheel_radius, params
        )
        state = np.asarray(state).ravel()
        worst = max(worst, float(np.max(np.abs(np.asarray(measured).ravel() - true_pose))))
    assert worst < 1e-6


def test_numpy_scalars_are_accepted_for_the_cutoff() -> None:
    for cutoff in (np.float32(20.0), np.int64(20)):
        assert EncoderSensing(cutoff_hz=cutoff) == EncoderSensing(cutoff_hz=20.0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="cutoff_hz must be a number in Hz"):
        EncoderSensing(cutoff_hz="20")  # type: ignore[arg-type]
    for value in (10**400, math.inf, math.nan):
        with pytest.raises(ParameterError, match="cutoff_hz must be a finite number > 0 Hz"):
            EncoderSensing(cutoff_hz=value)
