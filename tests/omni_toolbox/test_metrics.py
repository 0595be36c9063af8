"""Metrics against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_toolbox.exceptions import ParameterError
from omni_toolbox.metrics import batch_metrics, compute_metrics, metrics_table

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
    assert "iae theta [rad s]" in table
    with pytest.raises(ParameterError, match="error must have shape"):
        compute_metrics(T, np.zeros((3, 3)), np.zeros((len(T), 3)), 24.0)
    with pytest.raises(ParameterError, match="t must be at least 2 increasing times"):
        compute_metrics(T[::-1], _exponential(), np.zeros((len(T), 3)), 24.0)


def test_batch_metrics_equal_the_per_run_metrics() -> None:
    rng = np.random.default_rng(0)
    error = rng.normal(size=(3, len(T), 3)) * np.exp(-T)[None, :, None] * 0.01
    voltage = np.clip(rng.normal(size=(3, len(T), 3)) * 20, -24, 24)
    batch = batch_metrics(T, error, voltage, 24.0)
    assert batch.iae.shape == (3, 3) and batch.effort.shape == (3,)
    for i in range(3):
        assert batch.run(i) == compute_metrics(T, error[i], voltage[i], 24.0)
        # Independent spot checks of the vectorised code.
        last = np.flatnonzero(np.abs(error[i, :, 0]) > 1e-3)[-1]
        assert batch.run(i).settling_time[0] == T[last + 1]
        assert batch.run(i).chattering == pytest.approx(np.abs(np.diff(voltage[i], axis=0)).sum())
