"""The comparison PID of eq. (36): closed form and pole placement."""

from __future__ import annotations

import control
import numpy as np
import pytest

from design.pid import pid_gains


def test_default_pid_matches_gains_default() -> None:
    assert pid_gains(100.0, 20.0) == pytest.approx((300.0, 1000.0, 30.0), rel=1e-9)


@pytest.mark.parametrize(("omega_n", "zeta", "alpha"), [(10.0, 1.0, 1.0), (6.0, 0.7, 2.0)])
def test_pid_places_the_three_poles(omega_n: float, zeta: float, alpha: float) -> None:
    kp, ki, kd = pid_gains(omega_n**2, 2.0 * zeta * omega_n, alpha=alpha)
    closed = control.feedback(control.tf([kd, kp, ki], [1.0, 0.0, 0.0, 0.0]), 1)
    expected = np.roots(np.polymul([1, alpha * omega_n], [1, 2 * zeta * omega_n, omega_n**2]))
    np.testing.assert_allclose(
        np.sort_complex(control.poles(closed)), np.sort_complex(expected), atol=1e-4
    )
    assert kd == pytest.approx((2 * zeta + alpha) * omega_n)
    assert ki == pytest.approx(alpha * omega_n**3)
