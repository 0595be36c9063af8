"""delta: the derivation of d against the numeric model, the bound against samples of the box."""

from __future__ import annotations

import numpy as np
import pytest

from design.perturbation import perturbation, perturbation_bound
from design.uncertainty import RELATIVE_PARAMETERS, UncertaintySpec
from omni_toolbox import model
from omni_toolbox.params import RobotParams

ENVELOPE = (0.4, 0.4, 0.5)


def test_d_closes_e_ddot_equals_u_plus_d_on_the_model() -> None:
    """e'' = U + d with U_C from eq. (35) on the nominal model and the real robot's eq. (9)."""
    rng = np.random.default_rng(1)
    nominal = RobotParams.default()
    box = UncertaintySpec.default()
    for _ in range(20):
        real = box.perturb(nominal, {n: rng.uniform(-1, 1) for n in RELATIVE_PARAMETERS})
        pose = rng.normal(size=3)
        velocity = rng.normal(size=3)
        des_acc = rng.normal(size=3)
        u = rng.normal(size=3)
        load = rng.normal(size=3)
        damping, _ = model.dynamics_matrices(nominal, pose[2])
        command = model.input_allocation(nominal, pose[2]) @ (des_acc - damping @ velocity - u)
        real_acc = model.acceleration(real, pose, velocity, command, load)
        d = perturbation(nominal, real, pose, velocity, command, load)
        np.testing.assert_allclose(des_acc - real_acc, u + d, atol=1e-10)
        # The hint's form: (I - B B^+)(P_des'' - U) - (A - B B^+ A^) P' - H F.
        a_real, b_real = model.dynamics_matrices(real, pose[2])
        mix = b_real @ model.input_allocation(nominal, pose[2])
        other = (
            (np.eye(3) - mix) @ (des_acc - u)
            - (a_real - mix @ damping) @ velocity
            - model.inverse_mass_matrix(real) @ load
        )
        np.testing.assert_allclose(d, other, atol=1e-10)


def test_bound_covers_random_plants_states_and_loads_in_the_box() -> None:
    rng = np.random.default_rng(2)
    nominal = RobotParams.default()
    box = UncertaintySpec.default()
    bound = perturbation_bound(nominal, box, velocity_envelope=ENVELOPE)
    worst = np.zeros(3)
    volts = nominal.voltage_limit
    for corner in box.corners(nominal):
        theta = rng.uniform(0, 2 * np.pi, 500)
        pose = np.stack([np.zeros(500), np.zeros(500), theta], axis=-1)
        velocity = rng.uniform(-1, 1, (500, 3)) * ENVELOPE
        voltage = rng.choice([-volts, volts], (500, 3))
        angle = rng.uniform(0, 2 * np.pi, 500)
        load = np.stack(
            [box.force * np.cos(angle), box.force * np.sin(angle), box.torque * np.sign(angle - 3)],
            axis=-1,
        )
        d = perturbation(nominal, corner, pose, velocity, voltage, load)
        worst = np.maximum(worst, np.max(np.abs(d), axis=0))
    assert np.all(worst <= np.array(bound.delta))
    assert np.all(np.array(bound.delta_corners) <= np.array(bound.delta))
    # Not wildly conservative: random samples reach most of it.
    assert np.all(worst >= 0.7 * np.array(bound.delta))


def test_exact_plant_and_no_load_give_zero() -> None:
    box = UncertaintySpec(
        mass=0,
        inertia=0,
        torque_constant=0,
        armature_resistance=0,
        wheel_radius=0,
        force=0,
        torque=0,
    )
    bound = perturbation_bound(RobotParams.default(), box, velocity_envelope=ENVELOPE)
    assert bound.delta == pytest.approx((0.0, 0.0, 0.0))


def test_load_part_is_force_over_the_lightest_mass() -> None:
    box = UncertaintySpec(
        mass=0.25,
        inertia=0.5,
        torque_constant=0,
        armature_resistance=0,
        wheel_radius=0,
        force=3.0,
        torque=0.4,
    )
    robot = RobotParams.default()
    bound = perturbation_bound(robot, box, velocity_envelope=ENVELOPE)
    assert bound.load_part == pytest.approx(
        (3.0 / (0.75 * robot.mass), 3.0 / (0.75 * robot.mass), 0.4 / (0.5 * robot.inertia))
    )


@pytest.mark.parametrize(
    "angles", [None, (0.3, 0.3 + 2 * np.pi / 3, 0.3 + 4 * np.pi / 3), (0.0, 1.4, 3.3, 4.9)]
)
def test_scalars_read_off_the_model_match_the_motor_constants(angles: object) -> None:
    """alpha = g^2 K_t K_b / (R_a R_w^2) h and beta = g K_t / (R_w R_a) h, by hand."""
    import dataclasses

    from design.perturbation import _scalars

    robot = dataclasses.replace(RobotParams.default(), back_emf_constant=0.03)
    if angles is not None:
        robot = dataclasses.replace(robot, wheel_angles=angles)
    h = np.array([1 / 6.0, 1 / 6.0, 1 / 0.08])
    motor = 14.0 * 0.026 / (0.03 * 7.1)
    damping = 14.0**2 * 0.026 * 0.03 / (7.1 * 0.03**2)
    alpha, beta, inverse_mass = _scalars(robot)
    np.testing.assert_allclose(inverse_mass, h, rtol=1e-14)
    np.testing.assert_allclose(beta, motor * h, rtol=1e-12)
    np.testing.assert_allclose(alpha, damping * h, rtol=1e-12)
    if angles is None:  # the closed forms of eq. (9): a_1 = -3/2 alpha_x, b_1 = beta_x / 2
        closed = model.coefficients(robot)
        assert closed.a_1 == pytest.approx(-1.5 * alpha[0])
        assert closed.a_2 == pytest.approx(-3.0 * 0.15**2 * alpha[2])
        assert closed.b_1 == pytest.approx(beta[0] / 2)
        assert closed.b_2 == pytest.approx(0.15 * beta[2])
