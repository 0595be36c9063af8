"""The sign conventions of omni_toolbox.conventions, checked on the numeric model."""

from __future__ import annotations

import numpy as np
from hypothesis import given

from omni_toolbox import conventions, laws, model
from omni_toolbox.gains import Gains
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


def test_the_law_with_these_signs_gives_a_stable_error_dynamics() -> None:
    # The project's PID law (eqs. (36), (37)) on the NumPy plant of eq. (9): the map
    # (e, e') -> (e', e'') must be the double integrator closed by U = -K_p e - K_d e',
    # with eigenvalues the roots of p^2 + K_d p + K_p (left half plane). A sign slip
    # in e (eq. (30)), in U (eq. (35)) or in the plant moves them to the right.
    robot, gains = RobotParams.default(), Gains.default()
    law = laws.law_function("pid", robot, gains)
    theta, eps = 0.4, 1e-5  # small errors: no saturation, the law is affine
    reference = np.array([0.1, -0.2, theta, 0.05, 0.02, 0.0, 0.0, 0.0, 0.0])

    def error_rates(error: np.ndarray) -> np.ndarray:
        pose, velocity = reference[:3] - error[:3], reference[3:6] - error[3:]
        voltage = np.asarray(law(np.zeros(3), pose, velocity, reference)[0]).ravel()
        accel = model.acceleration(robot, pose, velocity, voltage)
        return np.concatenate([error[3:], reference[6:] - accel])

    base = error_rates(np.zeros(6))
    columns = [(error_rates(eps * unit) - base) / eps for unit in np.eye(6)]
    closed_loop = np.array(columns).T
    kp, kd = np.array(gains.column("kp_pid")), np.array(gains.column("kd_pid"))
    expected = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.diag(kp), -np.diag(kd)]])
    np.testing.assert_allclose(closed_loop, expected, rtol=1e-6, atol=1e-6 * kp.max())
    eigenvalues = np.linalg.eigvals(closed_loop)
    assert np.all(eigenvalues.real < 0)
    # Characteristic polynomial: the product of the three axes' p^2 + K_d p + K_p.
    expected_poly = np.array([1.0])
    for p, d in zip(kp, kd, strict=True):
        expected_poly = np.polymul(expected_poly, [1.0, d, p])
    np.testing.assert_allclose(np.poly(closed_loop), expected_poly, rtol=1e-5)


def test_wrap_angle_against_the_complex_argument() -> None:
    # np.angle(exp(i a)) is an independent route to (-pi, pi].
    rng = np.random.default_rng(3)
    angles = np.concatenate([rng.uniform(-50, 50, 2000), rng.uniform(-4, 4, 2000)])
    wrapped = conventions.wrap_angle(angles)
    np.testing.assert_allclose(wrapped, np.angle(np.exp(1j * angles)), rtol=0, atol=1e-12)
    assert np.all((wrapped > -np.pi) & (wrapped <= np.pi))


def test_wrap_angle_is_exact_at_the_ends_and_inside() -> None:
    pi = np.pi
    for angle in (pi, -pi, 3 * pi, -3 * pi):
        assert conventions.wrap_angle(angle) == pi
    inside = np.array([np.nextafter(pi, 0), np.nextafter(-pi, 0), 0.5, -2.0, 1e-300])
    np.testing.assert_array_equal(conventions.wrap_angle(inside), inside)
    assert -pi < conventions.wrap_angle(np.nextafter(pi, 4)) < -pi + 1e-15
    # In single precision (the float C export) the quotients at the ends are exact too.
    pi_f, two_pi_f = np.float32(np.pi), np.float32(2 * np.pi)
    assert two_pi_f == 2 * pi_f
    assert (-pi_f - pi_f) / two_pi_f == np.float32(-1.0)
    assert (pi_f - pi_f) / two_pi_f == np.float32(0.0)
