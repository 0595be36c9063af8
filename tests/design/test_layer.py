"""The boundary-layer bound: the per-axis loop against the model, ||T||_1 against python-control."""

from __future__ import annotations

from typing import Any

import control
import numpy as np
import pytest

from design.layer import layer_bound, layer_gain
from design.perturbation import _scalars
from design.tune import tune as design_tune
from design.uncertainty import RELATIVE_PARAMETERS, UncertaintySpec
from omni_toolbox import model
from omni_toolbox.exceptions import SpecError
from omni_toolbox.gains import AxisGains
from omni_toolbox.params import RobotParams


def tune(*args: Any, **kwargs: Any) -> Any:
    """``design.tune.tune`` that returns uncertified designs: these tests check other things."""
    return design_tune(*args, **{"allow_saturation": True, **kwargs})


LAYER = AxisGains(kp=100.0, kd=20.0, rho=0.1, phi=1e-3, kp_pid=1, ki_pid=1, kd_pid=1)


def test_error_dynamics_are_r_u_minus_c_edot_plus_w0_on_the_model() -> None:
    rng = np.random.default_rng(3)
    nominal = RobotParams.default()
    box = UncertaintySpec.default()
    alpha_hat, beta_hat, _ = _scalars(nominal)
    gram = np.diag(model.wheel_matrix(nominal) @ model.wheel_matrix(nominal).T)
    for _ in range(10):
        real = box.perturb(nominal, {n: rng.uniform(-1, 1) for n in RELATIVE_PARAMETERS})
        alpha, beta, h = _scalars(real)
        r, c = beta / beta_hat, (alpha - beta / beta_hat * alpha_hat) * gram
        theta = rng.uniform(0, 2 * np.pi)
        ref_vel, ref_acc, e_dot = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        u, load = rng.normal(size=3), rng.normal(size=3)
        velocity = ref_vel - e_dot
        damping, _ = model.dynamics_matrices(nominal, theta)
        command = model.input_allocation(nominal, theta) @ (ref_acc - damping @ velocity - u)
        pose = np.array([0.0, 0.0, theta])
        e_ddot = ref_acc - model.acceleration(real, pose, velocity, command, load)
        w0 = (1 - r) * ref_acc + c * ref_vel - h * load
        np.testing.assert_allclose(e_ddot, r * u - c * e_dot + w0, atol=1e-10)


@pytest.mark.parametrize(("r", "c"), [(1.0, 0.0), (0.6, -6.0), (1.8, 8.0), (0.6, -22.0)])
def test_layer_gain_matches_python_control(r: float, c: float) -> None:
    ts = 1e-3
    kp_eq, ki_eq, kd_eq = LAYER.equivalent_pid
    plant = control.sample_system(
        control.ss([[0, 1], [0, -c]], [[0, 0], [r, 1]], np.eye(2), np.zeros((2, 2))), ts
    )
    # States [z, e, e', U_prev]; input w_0 held; output s = K_p z + K_d e + e'.
    a = np.zeros((4, 4))
    a[0, :2] = [1.0, ts]
    a[1:3, 1:3] = plant.A
    a[1:3, 3] = plant.B[:, 0]
    a[3, :3] = [-ki_eq, -kp_eq, -kd_eq]
    b = np.zeros((4, 1))
    b[1:3, 0] = plant.B[:, 1]
    loop = control.ss(a, b, [[LAYER.kp, LAYER.kd, 1.0, 0.0]], [[0.0]], ts)
    pulse = np.zeros(6000)
    pulse[0] = 1.0  # w_0 = 1 over the first sample, held
    response = control.forced_response(loop, T=np.arange(6000) * ts, U=pulse)
    expected = np.sum(np.abs(np.ravel(response.outputs)))
    got, radius = layer_gain(LAYER, ts, np.array([r]), np.array([c]))
    assert got[0] == pytest.approx(expected, rel=1e-6)
    assert radius[0] < 1.0


def test_nominal_layer_gain_is_t_s_over_kappa() -> None:
    got, _ = layer_gain(LAYER, 1e-3, np.array([1.0]), np.array([0.0]))
    assert got[0] == pytest.approx(1e-3 / 0.1, rel=1e-3)


def test_layer_delta_is_the_load_alone_for_an_exact_robot() -> None:
    box = UncertaintySpec(
        mass=0, inertia=0, torque_constant=0, armature_resistance=0, wheel_radius=0,
        force=1.0, torque=0.1,
    )  # fmt: skip
    robot = RobotParams.default()
    bound = layer_bound(
        robot, box, ((100.0, 20.0),) * 3, sample_time=1e-3, kappa=0.1,  # type: ignore[arg-type]
        velocity_envelope=(0.3, 0.3, 0.0), acceleration_envelope=(0.5, 0.5, 0.0),
    )  # fmt: skip
    expected = (1.0 / robot.mass, 1.0 / robot.mass, 0.1 / robot.inertia)
    assert bound.delta == pytest.approx(expected, rel=1e-3)


def test_layer_is_tighter_than_the_voltage_range_for_the_default_robot() -> None:
    voltage = tune(bound="voltage")
    layer = tune(bound="layer")
    assert all(
        a.bounds.delta < b.bounds.delta for a, b in zip(layer.axes, voltage.axes, strict=True)
    )


def test_layer_refuses_an_asymmetric_robot() -> None:
    robot = RobotParams(
        mass=8, inertia=0.15, body_radius=0.2, wheel_radius=0.05, torque_constant=0.03,
        armature_resistance=2, wheel_angles=(0.0, 1.5707963, 3.14159265, 4.71238898),
    )  # fmt: skip
    with pytest.raises(SpecError, match="bound 'layer' needs three wheels 120 deg apart"):
        tune(robot, bound="layer")
