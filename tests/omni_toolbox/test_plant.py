"""The CasADi plant of eq. (9) against the independent NumPy model, on random robots."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from omni_toolbox import model, plant
from omni_toolbox.disturbances import (
    ConstantLoad,
    SineLoad,
    StepLoad,
    WheelFriction,
    disturbance_parameters,
    world_load,
)
from omni_toolbox.integrate import rk4_step
from omni_toolbox.params import RobotParams
from tests.conftest import robots

DEFAULT = RobotParams.default()


def _oracle(robot: RobotParams, state: np.ndarray, voltage: np.ndarray, t: float, p_dist):  # type: ignore[no-untyped-def]
    """d/dt [pose, velocity, phi] from omni_toolbox.model (NumPy), friction by hand."""
    applied = np.clip(voltage, -robot.voltage_limit, robot.voltage_limit)
    derivative = model.state_derivative(robot, state[:6], applied, world_load(t, p_dist))
    omega = model.wheel_speeds(robot, state[2], state[3:6])
    rim = robot.wheel_radius * omega
    viscous, coulomb, speed = p_dist[12:15]
    traction = -viscous * rim - coulomb * np.tanh(rim / speed)
    world = model.rotation(state[2]) @ model.wheel_matrix(robot)
    derivative[3:6] += model.inverse_mass_matrix(robot) @ world @ traction
    return np.concatenate([derivative, omega])


@given(
    robots(),
    st.integers(0, 2**32 - 1),
    st.floats(0.0, 3.0),
    st.booleans(),
)
def test_derivative_equals_the_numpy_model(
    robot: RobotParams, seed: int, t: float, loaded: bool
) -> None:
    rng = np.random.default_rng(seed)
    n = robot.n_wheels
    disturbances = (
        [
            ConstantLoad(*rng.normal(size=3)),
            StepLoad(t=1.0, fx=rng.normal(), m=rng.normal()),
            SineLoad(freq=2.0, fy=rng.normal(), phase=0.4),
            WheelFriction(viscous=rng.uniform(0, 2), coulomb=rng.uniform(0, 1), speed=0.02),
        ]
        if loaded
        else []
    )
    p_dist = disturbance_parameters(disturbances)
    state = np.concatenate([rng.normal(size=3) * 2, rng.normal(size=3), rng.normal(size=n)])
    voltage = rng.uniform(-1.5, 1.5, size=n) * robot.voltage_limit  # some beyond the limit
    function = plant.derivative_function(robot.wheel_angles)
    got = np.asarray(function(state, voltage, t, plant.plant_parameters(robot), p_dist)).ravel()
    expected = _oracle(robot, state, voltage, t, p_dist)
    scale = 1.0 + np.abs(expected)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-11 * scale.max())


@given(robots(), st.integers(0, 2**32 - 1))
def test_dynamics_pieces_equal_the_numpy_model(robot: RobotParams, seed: int) -> None:
    rng = np.random.default_rng(seed)
    theta, velocity, voltage = rng.normal(), rng.normal(size=3), rng.normal(size=robot.n_wheels)
    acceleration = rng.normal(size=3)
    params = {k: getattr(robot, k) for k in ("mass", "inertia", "body_radius")}
    params |= {"force_gain": robot.force_gain, "damping_gain": robot.damping_gain}
    symbol = ca.SX.sym("theta")
    dynamics = plant.Dynamics(robot.wheel_angles, symbol, params)
    pieces = ca.Function(
        "pieces",
        [symbol],
        [
            dynamics.damping(ca.DM(velocity)),
            dynamics.forward(ca.DM(voltage)),
            dynamics.allocate(ca.DM(acceleration)),
            dynamics.rim_speeds(ca.DM(velocity)),
        ],
    )
    damping, forward, allocated, rim = (np.asarray(v).ravel() for v in pieces(theta))
    a_w, b_w = model.dynamics_matrices(robot, theta)
    np.testing.assert_allclose(damping, a_w @ velocity, rtol=1e-11, atol=1e-11 * np.abs(a_w).max())
    np.testing.assert_allclose(forward, b_w @ voltage, rtol=1e-11, atol=1e-11 * np.abs(b_w).max())
    inverse = model.input_allocation(robot, theta)
    np.testing.assert_allclose(
        allocated, inverse @ acceleration, rtol=1e-10, atol=1e-10 * np.abs(inverse).max()
    )
    expected_rim = robot.wheel_radius * model.wheel_speeds(robot, theta, velocity)
    np.testing.assert_allclose(rim, expected_rim, rtol=1e-12, atol=1e-12)


def test_symmetric_shortcut_equals_the_general_branch() -> None:
    # A layout 1e-6 rad off symmetric takes the general branch; both must agree to ~1e-6.
    skewed = dataclasses.replace(DEFAULT, wheel_angles=(1e-6, 2 * math.pi / 3, 4 * math.pi / 3))
    assert plant.geometry(DEFAULT.wheel_angles).symmetric
    assert not plant.geometry(skewed.wheel_angles).symmetric
    state = np.array([0.1, -0.2, 0.7, 0.3, -0.4, 1.1, 0, 0, 0])
    p_dist = disturbance_parameters(())
    values = [
        np.asarray(
            plant.derivative_function(r.wheel_angles)(
                state, [3.0, -2.0, 1.0], 0.0, plant.plant_parameters(r), p_dist
            )
        ).ravel()
        for r in (DEFAULT, skewed)
    ]
    np.testing.assert_allclose(values[0], values[1], rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("substeps", [1, 3])
def test_step_function_is_rk4_of_the_numpy_model(substeps: int) -> None:
    robot = dataclasses.replace(DEFAULT, wheel_angles=(0.1, 1.9, 3.3, 4.8))  # general layout
    rng = np.random.default_rng(1)
    state = np.concatenate([rng.normal(size=6), np.zeros(4)])
    voltage = rng.uniform(-10, 10, size=4)
    h = 2e-3
    p_dist = disturbance_parameters([StepLoad(t=0.0, fx=0.5)])
    step = plant.step_function(robot.wheel_angles, substeps=substeps)
    got = np.asarray(step(state, voltage, 0.2, h, plant.plant_parameters(robot), p_dist)).ravel()
    expected = rk4_step(
        lambda x, t: _oracle(robot, x, voltage, t, p_dist), state, 0.2, h, substeps=substeps
    )
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-13)


def test_plant_parameters_follow_their_layout() -> None:
    vector = plant.plant_parameters(DEFAULT)
    assert plant.PLANT_PARAMETERS == (
        "mass",
        "inertia",
        "body_radius",
        "wheel_radius",
        "force_gain",
        "damping_gain",
        "voltage_limit",
    )
    assert vector.tolist() == [getattr(DEFAULT, name) for name in plant.PLANT_PARAMETERS]
    function = plant.derivative_function(DEFAULT.wheel_angles)
    assert function.name_in() == ["state", "voltage", "t", "p_plant", "p_dist"]
    assert [function.nnz_in(i) for i in range(5)] == [9, 3, 1, 7, 15]
    step = plant.step_function(DEFAULT.wheel_angles)
    assert step.name_in() == ["state", "voltage", "t", "h", "p_plant", "p_dist"]
    assert step.name_out() == ["state_next"]
