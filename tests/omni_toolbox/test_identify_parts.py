"""The parts of identification against independent oracles.

* ``play`` against a NumPy RK4 of :func:`omni_toolbox.model.state_derivative`;
* the excitation's limits and its predicted travel;
* the sandwich covariance against a Monte Carlo of a linear regression with
  autocorrelated noise (where the textbook covariance is too small);
* the physical solve against the closed forms of the groups;
* the compiled forward sensitivities against central differences.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from omni_toolbox import model
from omni_toolbox.disturbances import WheelFriction
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.identify import design_excitation, play
from omni_toolbox.identify.output_error import covariance, fit_percent
from omni_toolbox.identify.physical import FIXABLE, pinned_groups, solve_physical
from tests.omni_toolbox.test_identify import GUESS, TRUE


def _numpy_rk4(robot, t, voltage, coulomb=0.0, speed=0.01):  # type: ignore[no-untyped-def]
    """Eq. (9) from the NumPy model plus rim Coulomb friction, RK4 with ZOH, wheel angles by
    integrating eq. (5)."""
    angles = np.asarray(robot.wheel_angles)

    def derivative(x, u):  # type: ignore[no-untyped-def]
        state = x[:6]
        rim = robot.wheel_radius * model.wheel_speeds(robot, state[2], state[3:6])
        clipped = np.clip(u, -robot.voltage_limit, robot.voltage_limit)
        friction_volts = coulomb * np.tanh(rim / speed) / robot.force_gain
        xdot = model.state_derivative(robot, state, clipped - friction_volts)
        return np.concatenate([xdot, rim / robot.wheel_radius])

    x = np.zeros(6 + len(angles))
    out = [x]
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        u = voltage[k]
        k1 = derivative(x, u)
        k2 = derivative(x + 0.5 * h * k1, u)
        k3 = derivative(x + 0.5 * h * k2, u)
        k4 = derivative(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x)
    return np.array(out)


def test_play_matches_the_numpy_model() -> None:
    t = np.arange(801) * 1e-3
    voltage = np.column_stack([10 * np.sin(9 * t), 14 * np.cos(5 * t), -6 + 0 * t])  # clips
    log, counts = play(
        t, voltage, robot=TRUE, sensing="ideal", with_pose=True, with_currents=True,
        disturbances=[WheelFriction(coulomb=0.3)], current_noise=0.0,
    )  # fmt: skip
    oracle = _numpy_rk4(TRUE, t, voltage, coulomb=0.3)
    assert counts is None
    np.testing.assert_allclose(log.wheel_angle, oracle[:, 6:], atol=1e-9)
    np.testing.assert_allclose(log.pose, oracle[:, :3], atol=1e-9)
    assert np.max(np.abs(log.voltage)) == TRUE.voltage_limit  # the applied voltage is logged
    # Eq. (6): i = (u - K_b N omega) / R_a.
    omega = model.wheel_speeds(TRUE, oracle[:, 2], oracle[:, 3:6])
    expected = (log.voltage - TRUE.back_emf_constant * TRUE.gear_ratio * omega) / 3.2
    np.testing.assert_allclose(log.current, expected, atol=1e-9)
    # By default a current sensor's white noise, 0.01 A rms, on top.
    noisy, _ = play(
        t, voltage, robot=TRUE, sensing="ideal", with_currents=True,
        disturbances=[WheelFriction(coulomb=0.3)],
    )  # fmt: skip
    error = noisy.current - expected  # type: ignore[operator]
    assert float(np.std(error)) == pytest.approx(0.01, rel=0.05)
    assert abs(float(np.mean(error))) < 0.001


def test_encoder_counts_are_the_floor_of_the_angle() -> None:
    t = np.arange(500) * 1e-3
    voltage = np.column_stack([4 * np.sin(20 * t), 3 + 0 * t, -5 * np.cos(7 * t)])
    exact, _ = play(t, voltage, robot=TRUE, sensing="ideal")
    for seed in (0, 1):
        log, counts = play(t, voltage, robot=TRUE, sensing="encoder", seed=seed)
        quantum = 2 * math.pi / 2000
        zero = np.random.default_rng(seed).uniform(0, quantum, 3)
        np.testing.assert_array_equal(counts, np.floor((exact.wheel_angle + zero) / quantum))
        assert np.all(np.abs(log.wheel_angle - exact.wheel_angle) <= quantum)


@pytest.mark.parametrize("kind", ["multisine", "prbs"])
def test_excitation_keeps_its_limits(kind: str) -> None:
    excitation = design_excitation(GUESS, duration=3, kind=kind, max_travel=0.02, seed=4)  # type: ignore[arg-type]
    assert excitation.voltage.shape == (3001, 3)
    assert np.max(np.abs(excitation.voltage)) <= excitation.amplitude * (1 + 1e-12)
    assert excitation.amplitude <= GUESS.voltage_limit
    assert np.all(excitation.voltage[0] == 0) and np.allclose(excitation.voltage[-1], 0)
    # The travel it predicts is the nominal robot's, by an independent integration.
    oracle = _numpy_rk4(GUESS, excitation.t, excitation.voltage)
    travel = np.max(np.hypot(oracle[:, 0], oracle[:, 1]))
    assert excitation.predicted_travel == pytest.approx(travel, rel=1e-6)
    assert travel <= 0.02
    low, high = excitation.band
    assert 0 < low < high < 500
    # Every body axis gets a fair share of the power (the wheels are uncorrelated).
    angles = np.asarray(GUESS.wheel_angles)
    b_c = np.vstack([np.cos(angles), np.sin(angles), np.ones(3)])
    share = np.mean((excitation.voltage @ b_c.T) ** 2, axis=0) / np.sum(b_c**2, axis=1)
    assert np.all(share > 0.3 * np.mean(excitation.voltage**2))


def test_excitation_refuses_bad_options() -> None:
    with pytest.raises(ParameterError, match=r"--amplitude must be a number in \(0, 12\] V"):
        design_excitation(GUESS, duration=10, amplitude=13)
    with pytest.raises(ParameterError, match="--max-travel"):
        design_excitation(GUESS, duration=10, max_travel=0)
    with pytest.raises(ParameterError, match="--duration"):
        design_excitation(GUESS, duration=0.5)


def test_sandwich_covariance_holds_where_the_textbook_one_fails() -> None:
    """Linear regression ``y = x b + e`` with AR(1) noise (rho = 0.9) and a slow regressor."""
    rng = np.random.default_rng(0)
    samples, trials = 4000, 300
    k = np.arange(samples)
    x = np.column_stack([np.sin(2 * np.pi * k / 400), np.cos(2 * np.pi * k / 700)])
    estimates, sandwich, white = [], [], []
    for _ in range(trials):
        noise = lfilter([1.0], [1.0, -0.9], rng.normal(size=samples))
        b = np.linalg.lstsq(x, noise, rcond=None)[0]
        residual = noise - x @ b
        cov_s, cov_w, _ = covariance([x[:, None, :]], [residual[:, None]], 2)
        estimates.append(b)
        sandwich.append(np.diag(cov_s))
        white.append(np.diag(cov_w))
    spread = np.var(np.array(estimates), axis=0)
    assert np.mean(sandwich, axis=0) == pytest.approx(spread, rel=0.35)
    assert np.all(np.mean(white, axis=0) < 0.3 * spread)  # textbook: far too small here


def test_fit_percent_is_the_nrmse() -> None:
    y = np.column_stack([np.arange(10.0), np.ones(10)])
    assert fit_percent(y, y) == 100.0
    assert fit_percent(y, np.tile(y.mean(axis=0), (10, 1))) == pytest.approx(0.0)


def _groups(robot):  # type: ignore[no-untyped-def]
    g = robot.force_gain
    return np.log([g / robot.mass, g * robot.body_radius / robot.inertia, robot.damping_gain / g])


def test_physical_solve_against_the_closed_forms() -> None:
    groups = _groups(TRUE)
    cov = np.diag([1e-6, 4e-6, 1e-6])
    fixed = solve_physical(GUESS, groups, cov, fixes={"mass": 3.5}, currents=False, free=[True] * 3)
    assert all(fixed.identifiable)
    assert fixed.assumed_equal_constants
    for name in FIXABLE:
        assert fixed.value(name) == pytest.approx(float(getattr(TRUE, name)), rel=1e-12)
    # I_z = M L (g/M)/(g L/I): its log variance is the sum of the two groups'.
    j = FIXABLE.index("inertia")
    assert fixed.log_covariance[j, j] == pytest.approx(5e-6, rel=1e-9)
    free = solve_physical(GUESS, groups, cov, fixes={}, currents=False, free=[True] * 3)
    assert free.identifiable == (False, False, False, True, False)
    assert not free.assumed_equal_constants  # alone it would not complete the set
    assert free.value("back_emf_constant") == pytest.approx(0.018, rel=1e-12)
    currents = solve_physical(
        GUESS, np.append(groups, -math.log(3.2)), np.diag([1e-6] * 4), fixes={},
        currents=True, free=[True] * 4,
    )  # fmt: skip
    assert all(currents.identifiable)
    assert currents.value("armature_resistance") == pytest.approx(3.2, rel=1e-12)


def test_a_fixed_back_emf_pins_its_group() -> None:
    pins = pinned_groups(TRUE, {"back_emf_constant": 0.018}, assume=False)
    assert list(pins) == [2]
    assert math.exp(pins[2]) == pytest.approx(0.018 * 19 / 0.024)


def test_compiled_sensitivities_match_finite_differences() -> None:
    from omni_toolbox.identify.logs import Log
    from omni_toolbox.identify.output_error import simulate_logs

    t = np.arange(600) * 1e-3
    voltage = np.column_stack([6 * np.sin(9 * t), 5 * np.cos(5 * t), -4 * np.sin(13 * t)])
    log = Log("run", t, voltage, wheel_angle=np.zeros((600, 3)))
    g = TRUE.force_gain
    beta = np.array(
        [
            math.log(g / TRUE.mass),
            math.log(g * TRUE.body_radius / TRUE.inertia),
            math.log(TRUE.damping_gain / g),
            math.log(0.01),
            0.05,
            0.07,
            0.03,
        ]
    )
    velocity = np.array([0.05, -0.02, 0.3])
    base = simulate_logs([log], TRUE, beta, [velocity])[0]
    theta = np.concatenate([velocity, beta])
    step = 1e-6
    for j in range(len(theta)):
        up, down = theta.copy(), theta.copy()
        up[j] += step
        down[j] -= step
        phi_up = simulate_logs([log], TRUE, up[3:], [up[:3]])[0].phi
        phi_down = simulate_logs([log], TRUE, down[3:], [down[:3]])[0].phi
        numeric = (phi_up - phi_down) / (2 * step)
        np.testing.assert_allclose(base.sensitivity[:, :, j], numeric, atol=1e-6, rtol=1e-4)
