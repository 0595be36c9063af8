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
