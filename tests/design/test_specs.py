"""Each spec form gives what it promises, with python-control as the oracle."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from design.specs import LoopSpec, LQRSpec, PoleSpec, TransientSpec, pd_gains
from omni_toolbox.exceptions import SpecError


def _closed_loop(kp: float, kd: float) -> control.TransferFunction:
    return control.feedback(control.tf([kd, kp], [1.0, 0.0, 0.0]), 1)


@pytest.mark.parametrize(("omega_n", "zeta"), [(10.0, 1.0), (4.0, 0.5), (25.0, 0.8), (3.0, 1.5)])
def test_poles_land_where_asked(omega_n: float, zeta: float) -> None:
    kp, kd = pd_gains(PoleSpec(omega_n=omega_n, zeta=zeta))
    wn, damping, poles = control.damp(_closed_loop(kp, kd), doprint=False)
    expected = np.roots([1.0, 2.0 * zeta * omega_n, omega_n**2])
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(expected), atol=1e-6)
    if zeta <= 1.0:
        np.testing.assert_allclose(wn, omega_n, rtol=1e-6)
        np.testing.assert_allclose(damping, zeta, rtol=1e-6)


@pytest.mark.parametrize(("settling", "overshoot"), [(0.5, 0.0), (1.0, 5.0), (0.3, 20.0)])
def test_transient_spec_gives_its_settling_time_and_overshoot(
    settling: float, overshoot: float
) -> None:
    kp, kd = pd_gains(TransientSpec(settling_time=settling, overshoot=overshoot))
    times = np.linspace(0.0, 10.0 * settling, 40001)
    info = control.step_info(control.tf([kp], [1.0, kd, kp]), T=times)
    assert info["SettlingTime"] == pytest.approx(settling, rel=2e-3)
    assert info["Overshoot"] == pytest.approx(overshoot, abs=0.05)
    # The same numbers describe the error from e(0) = 1 at rest: e = 1 - y.
    response = control.initial_response(
        control.ss([[0.0, 1.0], [-kp, -kd]], [[0.0], [1.0]], [[1.0, 0.0]], 0), T=times, X0=[1, 0]
    )
    error = np.ravel(response.outputs)
    assert -np.min(error) * 100.0 == pytest.approx(overshoot, abs=0.05)


def test_lqr_matches_the_riccati_closed_form() -> None:
    q_e, q_de, r = 400.0, 3.0, 2.0
    kp, kd = pd_gains(LQRSpec(q_e=q_e, q_de=q_de, r=r))
    assert kp == pytest.approx(math.sqrt(q_e / r), rel=1e-9)
    assert kd == pytest.approx(math.sqrt(q_de / r + 2.0 * math.sqrt(q_e / r)), rel=1e-9)


@pytest.mark.parametrize(("crossover", "margin"), [(20.0, 60.0), (5.0, 45.0), (50.0, 80.0)])
def test_loop_spec_gives_its_crossover_and_phase_margin(crossover: float, margin: float) -> None:
    kp, kd = pd_gains(LoopSpec(crossover=crossover, phase_margin=margin))
    _, pm, _, _, wgc, _ = control.stability_margins(control.tf([kd, kp], [1.0, 0.0, 0.0]))
    assert wgc == pytest.approx(crossover, rel=1e-6)
    assert pm == pytest.approx(margin, rel=1e-6)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: PoleSpec(omega_n=-1.0, zeta=1.0), "omega_n must be a finite number > 0"),
        (lambda: PoleSpec(omega_n=1.0, zeta=0.0), "zeta must be a finite number > 0"),
        (lambda: TransientSpec(settling_time=1.0, overshoot=100.0), "overshoot must be"),
        (lambda: LQRSpec(q_e=0.0, q_de=1.0, r=1.0), "lqr_q[0]"),
        (lambda: LQRSpec(q_e=1.0, q_de=1.0, r=0.0), "lqr_r"),
        (lambda: LoopSpec(crossover=10.0, phase_margin=95.0), "phase_margin must be in (0, 90)"),
        (lambda: PoleSpec(omega_n=math.nan, zeta=1.0), "omega_n"),
    ],
)
def test_bad_specs_fail_naming_the_field(make, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SpecError, match=None) as info:
        make()
    assert message in str(info.value)


@settings(max_examples=40, deadline=None)
@given(
    omega_n=st.floats(min_value=0.1, max_value=300.0),
    zeta=st.floats(min_value=0.05, max_value=3.0),
)
def test_any_pole_spec_gives_the_characteristic_polynomial(omega_n: float, zeta: float) -> None:
    kp, kd = pd_gains(PoleSpec(omega_n=omega_n, zeta=zeta))
    assert kp == pytest.approx(omega_n**2, rel=1e-6)
    assert kd == pytest.approx(2.0 * zeta * omega_n, rel=1e-6)
