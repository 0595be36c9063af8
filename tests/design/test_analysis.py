"""Loop analysis: python-control's margins checked against a brute-force frequency sweep."""

from __future__ import annotations

import math

import numpy as np
import pytest

from design.analysis import analyse_loop, l1_norm
from design.plant import discrete_loop


def _sweep(kp: float, kd: float, ki: float, ts: float) -> tuple[float, float, float]:
    """Phase margin (deg), upper and lower gain margins of the sampled loop on a dense grid."""
    loop = discrete_loop(kp, kd, ki, ts)
    w = np.geomspace(0.5, 0.999 * np.pi / ts, 200001)
    z = np.exp(1j * w * ts)
    values = np.array([complex(np.ravel(loop(point))[0]) for point in z[::50]])
    w = w[::50]
    magnitude = np.abs(values)
    phase = np.unwrap(np.angle(values))
    cross = np.flatnonzero(np.diff(np.sign(magnitude - 1.0)))
    pm = min(
        180.0 + np.degrees(phase[i]) % 360.0 - 360.0 * (np.degrees(phase[i]) % 360.0 > 180)
        for i in cross
    )
    at_180 = np.flatnonzero(np.diff(np.sign(values.imag)) != 0)
    gains = [1.0 / magnitude[i] for i in at_180 if values[i].real < 0]
    upper = min((g for g in gains if g > 1), default=np.inf)
    lower = max((g for g in gains if g < 1), default=0.0)
    return pm, upper, lower


@pytest.mark.parametrize(
    ("kp", "kd", "ki"), [(100.0, 20.0, 0.0), (300.0, 30.0, 1000.0), (2100.0, 120.0, 10000.0)]
)
def test_sampled_margins_match_a_frequency_sweep(kp: float, kd: float, ki: float) -> None:
    report = analyse_loop(kp, kd, ki, 1e-3)
    pm, upper, lower = _sweep(kp, kd, ki, 1e-3)
    assert report.phase_margin_discrete_deg == pytest.approx(pm, abs=0.2)
    assert report.gain_margin_discrete == pytest.approx(upper, rel=2e-2)
    assert report.gain_margin_lower_discrete == pytest.approx(lower, rel=2e-2, abs=1e-9)


def test_l1_norm_of_a_first_order_lag_is_its_dc_gain() -> None:
    assert l1_norm((2.0,), (1.0, 4.0)) == pytest.approx(0.5, rel=1e-3)


@pytest.mark.parametrize("omega_n", [2.6, 2.8, 3.0, 3.1])
def test_bandwidth_where_control_bandwidth_gave_inf(omega_n: float) -> None:
    """zeta = 1 near omega_n = 3: the -3 dB point of (K_d s + K_p)/(s + omega_n)^2."""
    import control

    from design.specs import PoleSpec
    from design.tune import tune

    design = tune(spec=PoleSpec(omega_n=omega_n, zeta=1.0), allow_saturation=True)
    kp, kd = omega_n**2, 2.0 * omega_n
    closed = control.tf([kd, kp], [1.0, kd, kp])
    for axis in design.axes:
        bandwidth = axis.pd.bandwidth
        assert math.isfinite(bandwidth)
        gain = abs(complex(np.ravel(closed(1j * bandwidth))[0]))
        assert gain == pytest.approx(10.0 ** (-3.0 / 20.0), rel=1e-9)
        # The lowest such point: |T| stays above it below (it peaks above 1 first).
        below = np.abs(np.ravel(closed(1j * np.linspace(1e-3, bandwidth * 0.999, 400))))
        assert np.all(below > 10.0 ** (-3.0 / 20.0))
