"""Metrics against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_toolbox.exceptions import ParameterError
from omni_toolbox.metrics import (
    batch_metrics,
    compute_metrics,
    metrics_table,
    peak_voltage,
    tracking_errors,
)

T = np.linspace(0.0, 4.0, 4001)


def _exponential() -> np.ndarray:
    return np.stack([0.1 * np.exp(-T), -0.2 * np.exp(-2 * T), 0.05 * np.exp(-T / 2)], axis=1)


def test_error_metrics_match_closed_forms() -> None:
    m = compute_metrics(T, _exponential(), np.zeros((len(T), 3)), 24.0)
    iae = [0.1 * (1 - math.exp(-4)), 0.2 * (1 - math.exp(-8)) / 2, 0.05 * 2 * (1 - math.exp(-2))]
    np.testing.assert_allclose(m.iae, iae, rtol=1e-6)
    rms = [
        math.sqrt(0.01 * (1 - math.exp(-8)) / 2 / 4),
        math.sqrt(0.04 * (1 - math.exp(-16)) / 4 / 4),
    ]
    np.testing.assert_allclose(m.rms[:2], rms, rtol=1e-6)
    np.testing.assert_allclose(m.max_error, [0.1, 0.2, 0.05])
    # |e| = 0.2 exp(-2 t) enters the 1 mm band for good at t = ln(200) / 2;
    # 0.1 exp(-t) is still 1.8 mm at t = 4 s: never settled.
    assert m.settling_time[1] == pytest.approx(math.log(200) / 2, abs=2e-3)
    assert m.settling_time[0] == math.inf
    assert m.steady_state_error[0] == pytest.approx(0.1 * math.exp(-3), rel=1e-9)


def test_settling_is_infinite_when_the_last_sample_is_outside() -> None:
    error = np.zeros((len(T), 3))
    error[-1, 1] = 1.0
    m = compute_metrics(T, error, np.zeros((len(T), 3)), 24.0)
    assert m.settling_time == (0.0, math.inf, 0.0)


def test_voltage_metrics() -> None:
    voltage = np.zeros((len(T), 3))
    voltage[:, 0] = 24.0 * (T < 1.0)  # saturated for the first second
    voltage[:, 1] = 2.0 * np.sin(2 * np.pi * T)  # four periods: total variation 4 * 4 * 2 V
    m = compute_metrics(T, np.zeros((len(T), 3)), voltage, 24.0)
    assert m.saturation_time == pytest.approx(1.0, abs=1e-9)
    assert m.peak_voltage == 24.0
    assert m.chattering == pytest.approx(24.0 + 32.0, rel=1e-6)
    assert m.effort == pytest.approx(24.0**2 * 1.0 + 4.0 * 2.0, rel=2e-3)


def test_table_and_errors() -> None:
    m = compute_metrics(T, _exponential(), np.zeros((len(T), 3)), 24.0)
    table = metrics_table([("pid", m), ("ismc", m)])
    assert table.splitlines()[0].split() == ["pid", "ismc"]
    assert "integral of |e| theta [rad s]" in table
    assert "within 1 mm (x), 1 mm (y), 0.1 deg (theta)" in table
    with pytest.raises(ParameterError, match="error must have shape"):
        compute_metrics(T, np.zeros((3, 3)), np.zeros((len(T), 3)), 24.0)
    with pytest.raises(ParameterError, match="t must be at least 2 increasing times"):
        compute_metrics(T[::-1], _exponential(), np.zeros((len(T), 3)), 24.0)


def test_batch_metrics_match_closed_forms_per_run() -> None:
    # Run i: e = a_i exp(-t / tau_i) on every axis, constant voltages v_i on 3 wheels.
    amplitude = np.array([0.1, 0.02, 0.3])
    tau = np.array([0.5, 1.0, 2.0])
    volts = np.array([3.0, 12.0, 24.0])
    decay = amplitude[:, None] * np.exp(-T[None, :] / tau[:, None])
    error = np.repeat(decay[:, :, None], 3, axis=2)
    error[:, :, 1] *= -1.0  # the sign must not matter
    voltage = np.repeat(np.repeat(volts[:, None, None], len(T), axis=1), 3, axis=2)
    batch = batch_metrics(T, error, voltage, 24.0)
    assert batch.iae.shape == (3, 3) and batch.effort.shape == (3,)
    iae = amplitude * tau * (1 - np.exp(-4 / tau))
    rms = np.sqrt(amplitude**2 * tau / 2 * (1 - np.exp(-8 / tau)) / 4)
    for axis in range(3):
        np.testing.assert_allclose(batch.iae[:, axis], iae, rtol=1e-5)
        np.testing.assert_allclose(batch.rms[:, axis], rms, rtol=1e-5)
        np.testing.assert_allclose(batch.max_error[:, axis], amplitude, rtol=1e-12)
        np.testing.assert_allclose(
            batch.steady_state_error[:, axis], amplitude * np.exp(-3 / tau), rtol=1e-9
        )
    # |e| leaves the 1 mm band for good at t = tau ln(a / 1 mm): the first sample after it.
    # Run 2 (0.3 exp(-t / 2)) is still 41 mm off at t = 4 s: never settled.
    crossing = tau[:2] * np.log(amplitude[:2] / 1e-3)
    np.testing.assert_allclose(batch.settling_time[:2, 0], crossing, atol=1.5e-3)
    assert batch.settling_time[2, 0] == math.inf
    np.testing.assert_allclose(batch.effort, 3 * volts**2 * 4.0, rtol=1e-12)
    np.testing.assert_array_equal(batch.chattering, 0.0)
    np.testing.assert_array_equal(batch.peak_voltage, volts)
    np.testing.assert_allclose(batch.saturation_time, [0.0, 0.0, 4.0], atol=1e-12)
    alone = tracking_errors(T, error)  # the campaign's subset: the same definitions
    np.testing.assert_allclose(alone.rms[:, 2], rms, rtol=1e-5)
    np.testing.assert_array_equal(alone.steady_state_error, batch.steady_state_error)
    np.testing.assert_array_equal(peak_voltage(voltage), volts)
    # run(i) picks row i of every field.
    assert batch.run(2).max_error == pytest.approx((0.3, 0.3, 0.3))
    assert batch.run(0).effort == pytest.approx(3 * 9.0 * 4.0)


def test_batch_metrics_spot_checks_on_random_runs() -> None:
    rng = np.random.default_rng(0)
    error = rng.normal(size=(3, len(T), 3)) * np.exp(-T)[None, :, None] * 0.01
    voltage = np.clip(rng.normal(size=(3, len(T), 3)) * 20, -24, 24)
    batch = batch_metrics(T, error, voltage, 24.0)
    for i in range(3):
        # Independent spot checks of the vectorised code.
        last = np.flatnonzero(np.abs(error[i, :, 0]) > 1e-3)[-1]
        assert batch.run(i).settling_time[0] == T[last + 1]
        assert batch.run(i).chattering == pytest.approx(np.abs(np.diff(voltage[i], axis=0)).sum())
        assert batch.run(i).max_error[2] == np.abs(error[i, :, 2]).max()


@pytest.mark.parametrize(("omega_n", "zeta"), [(10.0, 1.0), (4.0, 0.7), (6.0, 1.5)])
def test_pd_settling_time_matches_the_design(omega_n: float, zeta: float) -> None:
    from design.specs import PoleSpec
    from design.tune import tune
    from omni_toolbox.metrics import pd_settling_time

    design = tune(spec=PoleSpec(omega_n=omega_n, zeta=zeta), allow_saturation=True)
    expected = design.axes[0].transient.settling_time
    got = pd_settling_time(omega_n**2, 2 * zeta * omega_n)
    assert got == pytest.approx(expected, rel=2e-3)


def test_pd_settling_time_closed_form_and_peak_after() -> None:
    import math

    from omni_toolbox.metrics import pd_settling_time, peak_after

    # Critical damping, omega 10: (1 + 10 t) exp(-10 t) = 0.02 at t = 0.58339 s.
    assert pd_settling_time(100.0, 20.0) == pytest.approx(0.58339, abs=1e-3)
    with pytest.raises(ParameterError, match="kp and kd"):
        pd_settling_time(0.0, 1.0)
    t = np.linspace(0.0, 2.0, 201)
    error = np.stack([np.exp(-t), 0.5 * np.exp(-t), np.where(t > 1.5, 0.3, 0.0)], axis=1)
    peaks = peak_after(t, error, (1.0, 0.5, 3.0))
    assert peaks[0] == pytest.approx(math.exp(-1.0))
    assert peaks[1] == pytest.approx(0.5 * math.exp(-0.5))
    assert math.isnan(peaks[2])  # no sample after t = 3 s
    both = peak_after(t, np.stack([error, 2 * error]), (1.0, 0.5, 1.6))
    assert both.shape == (2, 3) and both[1, 2] == pytest.approx(0.6)
