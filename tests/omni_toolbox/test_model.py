"""The numeric model of eqs. (1)-(9) against closed forms, identities and physics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from omni_toolbox import model
from omni_toolbox.exceptions import ParameterError, ParameterTypeError
from omni_toolbox.params import RobotParams, stack_params
from tests.conftest import angles_rad, robots, vectors3

ROBOT = RobotParams.default()

SQRT3 = math.sqrt(3.0)
PAPER = RobotParams(
    mass=6.0,
    inertia=0.08,
    body_radius=0.15,
    wheel_radius=0.03,
    torque_constant=0.026,
    armature_resistance=7.1,
)


def paper_closed_form(robot: RobotParams, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """A_w, B_w of eq. (9) as printed in equations.md; K_t -> g K_t, K_t^2 -> g^2 K_t K_b."""
    g, kt, kb = robot.gear_ratio, robot.torque_constant, robot.back_emf_constant
    m, iz, arm, rw, ra = (
        robot.mass,
        robot.inertia,
        robot.body_radius,
        robot.wheel_radius,
        robot.armature_resistance,
    )
    a1 = -3 * g**2 * kt * kb / (2 * rw**2 * m * ra)
    a2 = -3 * g**2 * kt * kb * arm**2 / (rw**2 * iz * ra)
    b1 = g * kt / (2 * rw * m * ra)
    b2 = g * kt * arm / (rw * iz * ra)
    c, s = math.cos(theta), math.sin(theta)
    b_w = np.array(
        [
            [2 * b1 * c, -b1 * c - SQRT3 * b1 * s, -b1 * c + SQRT3 * b1 * s],
            [2 * b1 * s, -b1 * s + SQRT3 * b1 * c, -b1 * s - SQRT3 * b1 * c],
            [b2, b2, b2],
        ]
    )
    return np.diag([a1, a1, a2]), b_w


def paper_t_matrix(arm: float, theta: float) -> np.ndarray:
    """T(theta) of eq. (5) as printed in equations.md."""
    c, s = math.cos(theta), math.sin(theta)
    return (
        np.array(
            [
                [2 * c, -c - SQRT3 * s, -c + SQRT3 * s],
                [2 * s, -s + SQRT3 * c, -s - SQRT3 * c],
                [1 / arm, 1 / arm, 1 / arm],
            ]
        )
        / 3
    )


def assert_rel(actual: np.ndarray, expected: np.ndarray, rel: float = 1e-12) -> None:
    """Agreement to ``rel`` of the largest entry (entries that should be 0 may be 1e-17)."""
    scale = max(np.max(np.abs(expected)), 1e-300)
    np.testing.assert_allclose(actual, expected, rtol=0, atol=rel * scale)


# -- eqs. (3)-(5) ----------------------------------------------------------------------


def test_paper_wheel_matrix_eq3() -> None:
    arm = PAPER.body_radius
    expected = np.array(
        [
            [1, -math.sin(math.pi / 6), -math.sin(math.pi / 6)],
            [0, math.cos(math.pi / 6), -math.cos(math.pi / 6)],
            [arm, arm, arm],
        ]
    )
    assert_rel(model.wheel_matrix(PAPER), expected, 1e-15)


def test_paper_gram_is_diagonal() -> None:
    b_k = model.wheel_matrix(PAPER)
    assert_rel(b_k @ b_k.T, np.diag([1.5, 1.5, 3 * PAPER.body_radius**2]), 1e-15)


@given(angles_rad)
def test_rotation_is_orthonormal(theta: float) -> None:
    rot = model.rotation(theta)
    assert_rel(rot @ rot.T, np.eye(3), 1e-15)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-14)


@given(robots(), angles_rad)
def test_kinematics_inverts_rim_speed_map(robot: RobotParams, theta: float) -> None:
    world = model.rotation(theta) @ model.wheel_matrix(robot)
    assert_rel(model.kinematics_matrix(robot, theta) @ world.T, np.eye(3), 1e-10)


@given(angles_rad)
def test_kinematics_matches_paper_closed_form(theta: float) -> None:
    assert_rel(model.kinematics_matrix(PAPER, theta), paper_t_matrix(PAPER.body_radius, theta))


@given(robots(), angles_rad, vectors3)
def test_wheel_speeds_round_trip(robot: RobotParams, theta: float, velocity: np.ndarray) -> None:
    omega = model.wheel_speeds(robot, theta, velocity)
    recovered = model.kinematics_matrix(robot, theta) @ (robot.wheel_radius * omega)
    np.testing.assert_allclose(recovered, velocity, atol=1e-9 * (1 + np.abs(velocity).max()))


def test_wheel_speeds_of_pure_translation_along_wheel_one() -> None:
    # At theta = 0 wheel 1 drives along x_w; 1 m/s along x turns it at 1/R_w rad/s
    # and wheels 2 and 3 at cos(120 deg)/R_w.
    omega = model.wheel_speeds(PAPER, 0.0, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(omega, np.array([1.0, -0.5, -0.5]) / PAPER.wheel_radius)


# -- eq. (9) -----------------------------------------------------------------------------


@given(robots(wheels=3), angles_rad)
def test_paper_closed_forms(robot: RobotParams, theta: float) -> None:
    # The closed forms are for this layout exactly: a drawn one 1e-10 rad off (allclose would
    # keep it) differs from them by 1e-10, above the 1e-12 the comparison asks.
    robot = dataclasses.replace(robot, wheel_angles=(0.0, 2 * math.pi / 3, 4 * math.pi / 3))
    damping, input_matrix = model.dynamics_matrices(robot, theta)
    expected_damping, expected_input = paper_closed_form(robot, theta)
    assert_rel(damping, expected_damping)
    assert_rel(input_matrix, expected_input)


@given(robots(wheels=3))
def test_coefficients_equal_general_formula(robot: RobotParams) -> None:
    robot = dataclasses.replace(
        robot, wheel_angles=(0.3, 0.3 + 2 * math.pi / 3, 0.3 - 2 * math.pi / 3)
    )
    coeffs = model.coefficients(robot)
    damping, input_matrix = model.dynamics_matrices(robot, 0.0)
    assert_rel(damping, np.diag([coeffs.a_1, coeffs.a_1, coeffs.a_2]))
    # Row 3 of B_w is b_2 for every wheel; the x-y columns have norm 2 b_1.
    assert_rel(input_matrix[2], np.full(3, coeffs.b_2))
    np.testing.assert_allclose(np.linalg.norm(input_matrix[:2], axis=0), 2 * coeffs.b_1, rtol=1e-12)


def test_coefficients_reject_other_layouts() -> None:
    four = dataclasses.replace(PAPER, wheel_angles=(0.0, 1.5, 3.0, 4.5))
    with pytest.raises(ParameterError, match="three wheels 120 deg apart"):
        model.coefficients(four)
    skewed = dataclasses.replace(PAPER, wheel_angles=(0.0, 2.0, 4.0))
    with pytest.raises(ParameterError, match="three wheels 120 deg apart"):
        model.coefficients(skewed)


@given(robots(wheels=3), angles_rad)
def test_det_b_w_closed_form_never_zero(robot: RobotParams, theta: float) -> None:
    robot = dataclasses.replace(robot, wheel_angles=(0.0, 2 * math.pi / 3, 4 * math.pi / 3))
    _, input_matrix = model.dynamics_matrices(robot, theta)
    g_kt = robot.gear_ratio * robot.torque_constant
    expected = (
        3
        * SQRT3
        * g_kt**3
        * robot.body_radius
        / (2 * robot.inertia * robot.mass**2 * robot.armature_resistance**3 * robot.wheel_radius**3)
    )
    assert np.linalg.det(input_matrix) == pytest.approx(expected, rel=1e-10)


@given(robots(wheels=3), angles_rad)
def test_inverse_rows_closed_form(robot: RobotParams, theta: float) -> None:
    robot = dataclasses.replace(robot, wheel_angles=(0.0, 2 * math.pi / 3, 4 * math.pi / 3))
    coeffs = model.coefficients(robot)
    k = np.arange(3)
    expected = np.stack(
        [
            np.cos(theta + 2 * np.pi * k / 3) / (3 * coeffs.b_1),
            np.sin(theta + 2 * np.pi * k / 3) / (3 * coeffs.b_1),
            np.full(3, 1 / (3 * coeffs.b_2)),
        ],
        axis=-1,
    )
    assert_rel(model.input_allocation(robot, theta), expected, 1e-11)


@given(robots(), angles_rad)
def test_allocation_is_minimum_norm_right_inverse(robot: RobotParams, theta: float) -> None:
    _, input_matrix = model.dynamics_matrices(robot, theta)
    allocation = model.input_allocation(robot, theta)
    # Rounding of a right inverse grows with the conditioning of B_w (heavy robots with
    # little inertia reach cond ~ 1e3): eps cond for B A = I, eps cond^2 against another
    # algorithm's pseudo-inverse. Factors measured over 3000 examples: 250 and 20.
    condition = np.linalg.cond(input_matrix)
    eps = np.finfo(float).eps
    assert_rel(input_matrix @ allocation, np.eye(3), max(1e-9, 1e4 * eps * condition))
    assert_rel(allocation, np.linalg.pinv(input_matrix), max(1e-9, 1e3 * eps * condition**2))


@given(robots(), angles_rad)
def test_b_w_has_full_rank_for_every_theta(robot: RobotParams, theta: float) -> None:
    _, input_matrix = model.dynamics_matrices(robot, theta)
    singular = np.linalg.svd(input_matrix, compute_uv=False)
    assert singular[-1] > 1e-9 * singular[0]


# -- physics: passivity and symmetry ------------------------------------------------------


@given(robots(), angles_rad)
def test_damping_dissipates_kinetic_energy(robot: RobotParams, theta: float) -> None:
    # dE/dt = v^T M A_w v with M = H^{-1}: M A_w must be symmetric negative definite.
    damping, _ = model.dynamics_matrices(robot, theta)
    mass_matrix = np.diag([robot.mass, robot.mass, robot.inertia])
    power = mass_matrix @ damping
    assert_rel(power, power.T, 1e-12)
    assert np.all(np.linalg.eigvalsh(0.5 * (power + power.T)) < 0)


def test_kinetic_energy_never_increases_with_zero_voltage() -> None:
    robot = RobotParams.default()

    def rhs(_: float, state: np.ndarray) -> np.ndarray:
        return model.state_derivative(robot, state, np.zeros(3))

    start = np.array([0.1, -0.2, 0.5, 1.0, -0.5, 4.0])
    solution = solve_ivp(rhs, (0.0, 1.0), start, rtol=1e-10, atol=1e-12, dense_output=True)
    velocity = solution.sol(np.linspace(0, 1, 400))[3:]
    energy = 0.5 * (
        robot.mass * (velocity[0] ** 2 + velocity[1] ** 2) + robot.inertia * velocity[2] ** 2
    )
    assert np.all(np.diff(energy) <= 1e-12)
    assert energy[-1] < 1e-3 * energy[0]


@given(robots(), angles_rad, st.floats(-math.pi, math.pi), vectors3, vectors3)
def test_rotation_equivariance(
    robot: RobotParams, theta: float, turn: float, velocity: np.ndarray, force: np.ndarray
) -> None:
    # Turning the whole scene by `turn` about the world origin turns the acceleration too.
    voltage = np.linspace(-3.0, 3.0, robot.n_wheels)
    turn_matrix = model.rotation(turn)
    pose = np.array([0.3, -0.1, theta])
    turned_pose = np.concatenate([turn_matrix[:2, :2] @ pose[:2], [theta + turn]])
    base = model.acceleration(robot, pose, velocity, voltage, force)
    turned = model.acceleration(
        robot, turned_pose, turn_matrix @ velocity, voltage, turn_matrix @ force
    )
    np.testing.assert_allclose(turned, turn_matrix @ base, atol=1e-9 * (1 + np.abs(base).max()))


def test_positive_voltage_on_all_wheels_turns_counter_clockwise() -> None:
    accel = model.acceleration(PAPER, [0, 0, 0], [0, 0, 0], [1.0, 1.0, 1.0])
    np.testing.assert_allclose(accel[:2], 0, atol=1e-15)
    assert accel[2] > 0


def test_disturbance_enters_through_h() -> None:
    accel = model.acceleration(PAPER, [0, 0, 1.0], [0, 0, 0], [0, 0, 0], [6.0, -12.0, 0.8])
    np.testing.assert_allclose(accel, [1.0, -2.0, 10.0], rtol=1e-15)


# -- batches ----------------------------------------------------------------------------------


@given(robots(), st.lists(angles_rad, min_size=1, max_size=6))
def test_theta_batch_equals_loop(robot: RobotParams, thetas: list[float]) -> None:
    damping, input_matrix = model.dynamics_matrices(robot, np.array(thetas))
    assert damping.shape == (len(thetas), 3, 3)
    assert input_matrix.shape == (len(thetas), 3, robot.n_wheels)
    for k, theta in enumerate(thetas):
        single_damping, single_input = model.dynamics_matrices(robot, theta)
        np.testing.assert_array_equal(damping[k], single_damping)
        np.testing.assert_array_equal(input_matrix[k], single_input)
    kinematics = model.kinematics_matrix(robot, np.array(thetas))
    np.testing.assert_allclose(kinematics[-1], model.kinematics_matrix(robot, thetas[-1]))


@given(st.lists(robots(wheels=3), min_size=1, max_size=5), st.data())
def test_robot_batch_equals_loop(robot_list: list[RobotParams], data: st.DataObject) -> None:
    size = len(robot_list)
    batch = stack_params(robot_list)
    states = np.array(
        [data.draw(st.lists(st.floats(-2, 2), min_size=6, max_size=6)) for _ in range(size)]
    )
    voltages = np.array(
        [data.draw(st.lists(st.floats(-24, 24), min_size=3, max_size=3)) for _ in range(size)]
    )
    batched = model.state_derivative(batch, states, voltages)
    looped = np.array(
        [
            model.state_derivative(r, x, u)
            for r, x, u in zip(robot_list, states, voltages, strict=True)
        ]
    )
    np.testing.assert_allclose(batched, looped, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(
        model.input_allocation(batch, states[:, 2]),
        np.array(
            [model.input_allocation(r, x[2]) for r, x in zip(robot_list, states, strict=True)]
        ),
        rtol=1e-12,
        atol=1e-12,
    )


def test_as_nlsys_matches_state_derivative() -> None:
    robot = RobotParams.default()
    system = model.as_nlsys(robot)
    state = np.array([0.1, 0.2, 0.3, 0.5, -0.4, 1.0])
    voltage = np.array([3.0, -2.0, 5.0])
    np.testing.assert_allclose(
        system.dynamics(0.0, state, voltage), model.state_derivative(robot, state, voltage)
    )
    assert system.state_labels == ["x", "y", "theta", "x_dot", "y_dot", "theta_dot"]
    assert system.input_labels == ["u_1", "u_2", "u_3"]


@pytest.mark.parametrize(
    ("theta", "error", "message"),
    [
        (
            None,
            ParameterTypeError,
            r"theta must be a real number or an array of real numbers, got None",
        ),
        ("0.3", ParameterTypeError, r"theta must be a real number .*got '0\.3'"),
        (True, ParameterTypeError, r"theta must be a real number"),
        (math.nan, ParameterError, r"theta must be finite, got nan"),
        ([0.1, math.inf], ParameterError, r"theta must be finite"),
    ],
)
def test_dynamics_matrices_refuse_bad_headings(theta: object, error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        model.dynamics_matrices(ROBOT, theta)  # type: ignore[arg-type]


def test_numpy_scalars_are_accepted_like_python_numbers() -> None:
    for theta in (np.float32(0.25), np.float64(0.25), np.int64(1)):
        a, b = model.dynamics_matrices(ROBOT, theta)
        expected_a, expected_b = model.dynamics_matrices(ROBOT, float(theta))
        np.testing.assert_array_equal(b, expected_b)
        np.testing.assert_array_equal(a, expected_a)


@pytest.mark.parametrize("argument", ["pose", "velocity", "voltage", "disturbance"])
def test_acceleration_refuses_non_finite_inputs(argument: str) -> None:
    values = {"pose": [0.0, 0.0, 0.1], "velocity": [0.1, 0.0, 0.0], "voltage": [1.0, 2.0, 3.0]}
    values["disturbance"] = [0.0, 0.0, 0.0]
    values[argument] = [0.0, math.nan, 0.0]
    with pytest.raises(ParameterError, match=rf"{argument} must be finite"):
        model.acceleration(ROBOT, **values)  # type: ignore[arg-type]
