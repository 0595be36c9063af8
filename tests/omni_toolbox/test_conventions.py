"""The sign conventions of omni_toolbox.conventions, checked on the numeric model."""

from __future__ import annotations

import numpy as np
from hypothesis import given

from omni_toolbox import conventions, model
from omni_toolbox.params import RobotParams
from tests.conftest import angles_rad, robots, vectors3


def test_orders_are_consistent() -> None:
    assert conventions.STATE == conventions.POSE + conventions.VELOCITY
    assert conventions.REFERENCE[:3] == tuple(f"{a}_des" for a in conventions.AXES)
    assert len(set(conventions.REFERENCE)) == 9
    assert conventions.wheel_names(4) == ("u_1", "u_2", "u_3", "u_4")


@given(robots(), angles_rad, vectors3, vectors3, vectors3)
def test_eq35_makes_error_acceleration_equal_u(
    robot: RobotParams,
    theta: float,
    velocity: np.ndarray,
    reference_acceleration: np.ndarray,
    virtual_input: np.ndarray,
) -> None:
    # e = P_des - P_w (eq. (30)); U_C = B_w^+ (P_des'' - A_w P_w' - U) (eq. (35))
    # must give e'' = P_des'' - P_w'' = U (eq. (34)) on the nominal plant.
    damping, _ = model.dynamics_matrices(robot, theta)
    voltage = model.input_allocation(robot, theta) @ (
        reference_acceleration - damping @ velocity - virtual_input
    )
    accel = model.acceleration(robot, [0.0, 0.0, theta], velocity, voltage)
    error_acceleration = reference_acceleration - accel
    scale = 1 + np.abs(reference_acceleration).max() + np.abs(damping @ velocity).max()
    np.testing.assert_allclose(error_acceleration, virtual_input, atol=1e-9 * scale)


def test_pd_with_these_signs_is_stable() -> None:
    # U = -K_p e - K_d e' (eq. (47)) on e'' = U: both roots in the left half plane.
    kp, kd = 100.0, 20.0
    roots = np.roots([1.0, kd, kp])
    assert np.all(roots.real < 0)
