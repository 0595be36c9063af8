"""The CasADi control laws against the NumPy model and hand-written equations."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from omni_toolbox import laws, model
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import AxisGains, Gains
from omni_toolbox.params import RobotParams

# A high voltage limit keeps the random samples unsaturated unless a test lowers it.
ROBOT = dataclasses.replace(RobotParams.default(), voltage_limit=1e4)
GAINS = Gains.default()
FIVE_WHEELS = dataclasses.replace(ROBOT, wheel_angles=(0.0, 1.0, 2.5, 4.0, 5.0))
SKEWED_THREE = dataclasses.replace(ROBOT, wheel_angles=(0.0, 1.8, 4.0))


def _evaluate(function: ca.Function, *args: object) -> list[np.ndarray]:
    return [np.asarray(v, dtype=float).ravel() for v in function.call(list(args))]


def _sample(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pose = rng.normal(size=3) * [0.2, 0.2, 1.0]
    velocity = rng.normal(size=3) * 0.1
    ref = rng.normal(size=9) * 0.1
    return pose, velocity, ref


def _nominal_voltage(robot: RobotParams, pose, velocity, ref, u) -> np.ndarray:
    """Eq. (35) in NumPy: B_w^+ (P_des'' - A_w P_w' - U)."""
    damping, _ = model.dynamics_matrices(robot, pose[2])
    return model.input_allocation(robot, pose[2]) @ (ref[6:9] - damping @ velocity - u)


@pytest.mark.parametrize("robot", [ROBOT, FIVE_WHEELS, SKEWED_THREE], ids=["3", "5", "skewed"])
def test_linearisation_inverts_the_numpy_model(robot: RobotParams) -> None:
    function = laws.linearisation_function(robot)
    rng = np.random.default_rng(1)
    for _ in range(5):
        theta, velocity, v = rng.normal() * 3, rng.normal(size=3), rng.normal(size=3)
        (voltage,) = _evaluate(function, theta, velocity, v)
        damping, input_matrix = model.dynamics_matrices(robot, theta)
        np.testing.assert_allclose(input_matrix @ voltage + damping @ velocity, v, atol=1e-10)
        # Minimum norm for n > 3: the NumPy pseudo-inverse gives the same voltages.
        expected = model.input_allocation(robot, theta) @ (v - damping @ velocity)
        np.testing.assert_allclose(voltage, expected, atol=1e-9)


@pytest.mark.parametrize("robot", [ROBOT, FIVE_WHEELS], ids=["3", "5"])
@pytest.mark.parametrize("kind", laws.LAW_KINDS)
def test_each_law_calls_cos_and_sin_of_theta_once(kind: laws.LawKind, robot: RobotParams) -> None:
    function = laws.law_function(kind, robot, GAINS)
    ops = [function.instruction_id(k) for k in range(function.n_instructions())]
    assert ops.count(ca.OP_COS) == 1
    assert ops.count(ca.OP_SIN) == 1


def test_ismc_matches_eqs_49_and_52_and_starts_on_the_surface() -> None:
    rng = np.random.default_rng(2)
    pose, velocity, ref = _sample(rng)
    law = laws.law_function("ismc", ROBOT, GAINS)
    init = laws.initial_state_function("ismc", ROBOT, GAINS)
    (x0,) = _evaluate(init, pose, velocity, ref)
    voltage, s, x_next, e, e_dot, u = _evaluate(law, x0, pose, velocity, ref)
    np.testing.assert_allclose(s, 0.0, atol=1e-14)  # eq. (22): s(0) = 0
    np.testing.assert_allclose(e, ref[:3] - pose)
    np.testing.assert_allclose(e_dot, ref[3:6] - velocity)
    kp, kd = np.array(GAINS.column("kp")), np.array(GAINS.column("kd"))
    np.testing.assert_allclose(u, -kp * e - kd * e_dot)
    np.testing.assert_allclose(voltage, _nominal_voltage(ROBOT, pose, velocity, ref, u), atol=1e-12)
    np.testing.assert_allclose(x_next[:3], GAINS.sample_time * e)
    np.testing.assert_allclose(x_next[3:], x0[3:])
    # Off the surface: eq. (49) with an arbitrary integral, and the boundary layer (52).
    x = np.concatenate([[0.01, -0.02, 0.03], x0[3:]])
    _, s, _, _, _, u = _evaluate(law, x, pose, velocity, ref)
    s_expected = e_dot + kd * e + kp * x[:3] - x0[3:]
    np.testing.assert_allclose(s, s_expected, atol=1e-14)
    rho, phi = np.array(GAINS.column("rho")), np.array(GAINS.column("phi"))
    np.testing.assert_allclose(u, -kp * e - kd * e_dot - rho * np.clip(s / phi, -1, 1))


def test_pid_matches_eq_36() -> None:
    rng = np.random.default_rng(3)
    pose, velocity, ref = _sample(rng)
    x = np.array([0.01, 0.02, -0.03])
    voltage, s, x_next, e, e_dot, u = _evaluate(
        laws.law_function("pid", ROBOT, GAINS), x, pose, velocity, ref
    )
    kp, ki, kd = (np.array(GAINS.column(n)) for n in ("kp_pid", "ki_pid", "kd_pid"))
    np.testing.assert_allclose(u, -kp * e - kd * e_dot - ki * x)
    np.testing.assert_allclose(s, x)
    np.testing.assert_allclose(voltage, _nominal_voltage(ROBOT, pose, velocity, ref, u), atol=1e-12)
    np.testing.assert_allclose(x_next, x + GAINS.sample_time * e)


def test_classical_smc_surface_and_switching() -> None:
    rng = np.random.default_rng(4)
    pose, velocity, ref = _sample(rng)
    _, s, _, e, e_dot, u = _evaluate(
        laws.law_function("smc", ROBOT, GAINS, smc_lambda=(5.0, 6.0, 7.0)),
        np.zeros(0),
        pose,
        velocity,
        ref,
    )
    lam = np.array([5.0, 6.0, 7.0])
    np.testing.assert_allclose(s, e_dot + lam * e)
    rho, phi = np.array(GAINS.column("rho")), np.array(GAINS.column("phi"))
    np.testing.assert_allclose(u, -lam * e_dot - rho * np.clip(s / phi, -1, 1))


def test_zero_boundary_layer_is_the_sign_function() -> None:
    axis = AxisGains(kp=100, kd=20, rho=3.0, phi=0.0, kp_pid=300, ki_pid=1000, kd_pid=30)
    gains = Gains(sample_time=1e-3, axes=(axis, axis, axis))
    law = laws.law_function("ismc", ROBOT, gains)
    pose, velocity, ref = np.zeros(3), np.zeros(3), np.zeros(9)
    for sign in (1.0, -1.0, 0.0):
        # s = K_p int e - s0; a tiny s must still switch fully (eq. (50)).
        x = np.array([sign * 1e-12, 0.0, 0.0, 0.0, 0.0, 0.0])
        _, s, _, _, _, u = _evaluate(law, x, pose, velocity, ref)
        assert np.sign(s[0]) == sign
        assert u[0] == pytest.approx(-3.0 * sign)


def test_saturation_and_back_calculation_anti_windup() -> None:
    robot = dataclasses.replace(ROBOT, voltage_limit=1.0)
    pose, velocity = np.array([0.0, 0.0, 0.3]), np.zeros(3)
    ref = np.array([0.5, -0.3, 0.4, 0, 0, 0, 0, 0, 0])  # a large error: saturates
    for kind in ("ismc", "pid"):
        law = laws.law_function(kind, robot, GAINS)
        plain = laws.law_function(kind, robot, GAINS, anti_windup=False)
        x = np.zeros(laws.state_size(kind))
        voltage, _, x_next, e, _, u = _evaluate(law, x, pose, velocity, ref)
        _, _, x_plain, _, _, _ = _evaluate(plain, x, pose, velocity, ref)
        assert np.max(np.abs(voltage)) == pytest.approx(1.0)
        command = _nominal_voltage(robot, pose, velocity, ref, u)
        assert np.max(np.abs(command)) > 1.0
        np.testing.assert_allclose(voltage, np.clip(command, -1.0, 1.0), atol=1e-12)
        # The achieved acceleration on the nominal model, and the documented update.
        damping, input_matrix = model.dynamics_matrices(robot, pose[2])
        achieved = ref[6:9] - damping @ velocity - input_matrix @ voltage
        if kind == "ismc":
            k_aw = np.array(GAINS.column("kp"))
        else:
            ki, kd = np.array(GAINS.column("ki_pid")), np.array(GAINS.column("kd_pid"))
            k_aw = ki * np.sqrt(kd / ki)
        expected = GAINS.sample_time * (e + (u - achieved) / k_aw)
        np.testing.assert_allclose(x_next[:3], expected, atol=1e-12)
        np.testing.assert_allclose(x_plain[:3], GAINS.sample_time * e)


def test_parametric_and_baked_laws_agree() -> None:
    rng = np.random.default_rng(5)
    p = laws.law_parameters(ROBOT, GAINS)
    assert len(p) == len(laws.LAW_PARAMETERS)
    assert p[laws.LAW_PARAMETERS.index("kd_theta")] == GAINS.axes[2].kd
    assert p[laws.LAW_PARAMETERS.index("force_gain")] == ROBOT.force_gain
    for kind in laws.LAW_KINDS:
        baked = laws.law_function(kind, ROBOT, GAINS)
        general = laws.parametric_law_function(kind, ROBOT.wheel_angles)
        pose, velocity, ref = _sample(rng)
        x = rng.normal(size=laws.state_size(kind)) * 0.01
        for a, b in zip(
            _evaluate(baked, x, pose, velocity, ref),
            _evaluate(general, x, pose, velocity, ref, p),
            strict=True,
        ):
            np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)


def test_bad_kind_is_rejected() -> None:
    expected = "controller must be one of ismc, pid, smc, sta, got 'lqr'"
    with pytest.raises(ParameterError, match=expected):
        laws.state_size("lqr")  # type: ignore[arg-type]


def test_default_smc_slope_is_the_pd_natural_frequency() -> None:
    assert laws.smc_lambda_default(GAINS) == (10.0, 10.0, 10.0)
    assert math.isclose(
        laws.law_parameters(ROBOT, GAINS)[laws.LAW_PARAMETERS.index("lambda_y")], 10
    )


@pytest.mark.parametrize("kind", laws.LAW_KINDS)
def test_a_heading_across_pi_acts_like_the_unwrapped_one(kind: laws.LawKind) -> None:
    # theta_des = -pi + 0.01 is the heading pi + 0.01: the error is +0.02 rad, not -2 pi.
    rng = np.random.default_rng(11)
    law = laws.law_function(kind, ROBOT, GAINS)
    init = laws.initial_state_function(kind, ROBOT, GAINS)
    pose = np.array([0.1, -0.05, math.pi - 0.01])
    velocity = rng.normal(size=3) * 0.1
    ref = np.concatenate([[0.12, -0.02, -math.pi + 0.01], rng.normal(size=6) * 0.1])
    unwrapped = ref.copy()
    unwrapped[2] = math.pi + 0.01
    for reference in (ref, unwrapped):
        assert np.all(np.isfinite(_evaluate(init, pose, velocity, reference)[0]))
    x0 = _evaluate(init, pose, velocity, ref)[0]
    np.testing.assert_allclose(x0, _evaluate(init, pose, velocity, unwrapped)[0], atol=1e-12)
    moved = pose + np.array([0.001, 0.002, -0.003])
    state = x0 + rng.normal(size=x0.shape) * 0.01
    wrapped_out = _evaluate(law, state, moved, velocity, ref)
    plain_out = _evaluate(law, state, moved, velocity, unwrapped)
    for name, a, b in zip(laws.LAW_OUTPUTS, wrapped_out, plain_out, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12, err_msg=name)
    e = wrapped_out[laws.LAW_OUTPUTS.index("e")]
    assert e[2] == pytest.approx(0.023, abs=1e-12)


def test_heading_error_wraps_whole_turns_and_keeps_the_half_open_end() -> None:
    law = laws.law_function("pid", ROBOT, GAINS)
    velocity, rest = np.zeros(3), np.zeros(6)
    for theta, theta_des, expected in [
        (0.0, math.pi, math.pi),  # the end pi is kept
        (0.0, -math.pi, math.pi),  # -pi is the same heading: (-pi, pi]
        (0.3, 0.3 + 6 * math.pi + 0.5, 0.5),
        (-40.0, 0.2, 0.2 + 40.0 - 6 * 2 * math.pi),
    ]:
        ref = np.concatenate([[0.0, 0.0, theta_des], rest])
        e = _evaluate(law, np.zeros(3), [0.0, 0.0, theta], velocity, ref)[3]
        assert e[2] == pytest.approx(expected, abs=1e-12)
        assert -math.pi < e[2] <= math.pi
