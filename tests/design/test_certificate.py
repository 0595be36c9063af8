"""The certificate: authority, the voltage the law needs, and refusals that say what to fix."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from design.certificate import _band_peak, axis_authority, voltage_need
from design.specs import PoleSpec
from design.transient import error_envelope, free_response, initial_error, sample_scenario
from design.tune import tune
from omni_toolbox import model
from omni_toolbox.exceptions import SpecError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import SCENARIOS, Scenario
from omni_toolbox.trajectories import Line
from omni_toolbox.uncertainty import UncertaintySpec

SMALL = UncertaintySpec(
    mass=0.05,
    inertia=0.05,
    torque_constant=0.02,
    armature_resistance=0.05,
    wheel_radius=0.01,
    force=1.0,
    torque=0.1,
)


def test_authority_is_three_b_v_for_the_symmetric_layout() -> None:
    robot = RobotParams.default()
    closed = model.coefficients(robot)
    authority = axis_authority(robot)
    assert authority[0] == pytest.approx(3 * closed.b_1 * 24.0)
    assert authority[1] == pytest.approx(3 * closed.b_1 * 24.0)
    assert authority[2] == pytest.approx(3 * closed.b_2 * 24.0)
    assert authority[2] == pytest.approx(3 * 24 * 3.204, rel=1e-3)  # the 231 rad/s^2 figure


def test_authority_is_reachable_and_not_exceeded_at_the_worst_heading() -> None:
    """Brute force over headings: pure-axis acceleration at the limit of the worst wheel."""
    robot = dataclasses.replace(RobotParams.default(), wheel_angles=(0.0, 1.4, 3.3, 4.9))
    authority = axis_authority(robot)
    theta = np.linspace(0.0, 2 * np.pi, 3601)
    allocation = model.input_allocation(robot, theta)  # (N, n, 3)
    for axis in range(3):
        largest = np.max(np.abs(allocation[:, :, axis]), axis=1)  # V per unit acceleration
        assert authority[axis] == pytest.approx(24.0 / np.max(largest), rel=1e-5)


def test_band_peak_matches_dense_sampling() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        a, b, c = rng.normal(size=3)
        centre, half = rng.uniform(-7, 7), rng.uniform(0, 4)
        grid = np.linspace(centre - half, centre + half, 20001)
        brute = np.max(np.abs(a * np.cos(grid) + b * np.sin(grid) + c))
        peak = _band_peak(np.array(a), np.array(b), np.array(c), np.array(centre), np.array(half))
        assert float(peak) == pytest.approx(brute, rel=1e-6, abs=1e-9)


def test_free_response_is_the_closed_form_of_critical_damping() -> None:
    times = np.linspace(0.0, 1.0, 1001)
    e0, de0 = free_response(
        np.full(3, 100.0), np.full(3, 20.0), np.array([0.1, 0.0, 0.2]), np.array([0.0, 0.3, 1.0]),
        times,
    )  # fmt: skip
    # e = (e(0) + (e'(0) + w e(0)) t) exp(-w t), w = 10
    for axis, (e, de) in enumerate(((0.1, 0.0), (0.0, 0.3), (0.2, 1.0))):
        slope = de + 10 * e
        exact = (e + slope * times) * np.exp(-10 * times)
        rate = (slope - 10 * (e + slope * times)) * np.exp(-10 * times)
        np.testing.assert_allclose(e0[:, axis], exact, atol=1e-12)
        np.testing.assert_allclose(de0[:, axis], rate, atol=1e-11)


def test_initial_error_of_the_paper_scenarios() -> None:
    error, rate = initial_error(SCENARIOS["line"])
    np.testing.assert_allclose(error, [-0.0865, 0.1455, -math.radians(9.263)])
    np.testing.assert_allclose(rate, [0.16, 0.2, 0.0])
    error, rate = initial_error(SCENARIOS["circle"])
    np.testing.assert_allclose(error, [0.2 - 0.0319, 0.0865, -math.radians(8.125)])
    np.testing.assert_allclose(rate, [0.0, 0.1 * math.pi, 0.0], atol=1e-15)


def test_voltage_need_bounds_every_command_the_envelope_allows() -> None:
    """Eq. (35) with the law of eq. (52) at random errors, rates, sat terms and headings."""
    robot = RobotParams.default()
    kp, kd = np.full(3, 100.0), np.full(3, 20.0)
    rho, phi = np.array([2.0, 3.0, 20.0]), np.array([0.02, 0.03, 0.2])
    case = sample_scenario(SCENARIOS["circle"], samples=401)
    e_bar, de_bar = error_envelope(case, kp, kd, phi, (np.full(3, 0.0736), np.full(3, 1.27)))
    need = np.array(voltage_need(robot, [(case, e_bar, de_bar)], kp=kp, kd=kd, rho=rho)
                    .voltage_needed)  # fmt: skip
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(40):
        frac = rng.uniform(-1, 1, size=(3, len(case.times), 3))
        e, de = frac[0] * e_bar, frac[1] * de_bar
        sigma = np.sign(frac[2])
        theta = case.reference.pose[:, 2] - e[:, 2]
        velocity = case.reference.velocity - de
        damping, _ = model.dynamics_matrices(robot, theta)
        u = -kp * e - kd * de - rho * sigma
        wanted = case.reference.acceleration - np.einsum("nij,nj->ni", damping, velocity) - u
        volts = np.einsum("nij,nj->ni", model.input_allocation(robot, theta), wanted)
        worst = max(worst, float(np.max(np.abs(volts) / need)))
    assert worst <= 1.0
    assert worst > 0.5  # the bound is not vacuous


def test_refusals_name_the_wheel_the_volts_the_axis_and_the_fix() -> None:
    """The "Measured" cases: 3 V drives, a 100 N load, the default robot's theta rho."""
    robot = RobotParams.default()
    cases = [
        (dataclasses.replace(robot, voltage_limit=3.0), UncertaintySpec.default(), "of 3 V"),
        (robot, UncertaintySpec(force=100.0), "of 24 V"),
        (robot, UncertaintySpec.default(), "of 24 V"),
    ]
    for nominal, box, limit in cases:
        with pytest.raises(SpecError) as info:
            tune(nominal, uncertainty=box)
        message = str(info.value)
        assert "\n" not in message
        assert "not certified: the drives saturate (wheel " in message and limit in message
        assert "the drives give" in message and "at rest" in message
        assert "lower the bandwidth" in message and "higher voltage_limit" in message
    with pytest.raises(SpecError, match="voltage bound not certified"):
        tune(robot, bound="voltage")


def test_allow_saturation_marks_the_gains_and_the_file_keeps_it(tmp_path: Path) -> None:
    design = tune(allow_saturation=True)
    assert not design.certified and design.gains.certified is False
    assert design.gains.certificate.startswith("not certified: the drives saturate")
    assert max(design.certificate.voltage_needed) > design.certificate.voltage_limit == 24.0
    path = tmp_path / "g.toml"
    design.gains.to_toml(path)
    again = Gains.from_toml(path)
    assert again.certified is False and again.certificate == design.gains.certificate
    # Deleted certificate lines claim nothing: the seal no longer ties the file, not certified.
    old = path.read_text()
    lines = [line for line in old.splitlines() if not line.startswith(("certified", "certificate"))]
    path.write_text("\n".join(lines) + "\n")
    assert Gains.from_toml(path).certified is False


def test_a_certified_design_says_what_it_covers() -> None:
    design = tune(spec=PoleSpec(omega_n=4.0, zeta=1.0), uncertainty=SMALL)
    assert design.certified and design.gains.certified is True
    assert max(design.certificate.voltage_needed) <= 24.0
    assert design.certificate.reason.startswith("certified (layer bound, no computation delay")
    assert design.scenarios == ("line", "circle")
    assert design.gains.spec["scenarios"] == ["line", "circle"]


def test_an_axis_with_model_uncertainty_never_gets_rho_zero() -> None:
    """A scenario that starts on its reference, theta_des constant and no torque load."""
    on_path = Scenario("on path", Line(velocity=(0.1, 0.0, 0.0)), (0.0, 0.0, 0.0), 2.0)
    box = dataclasses.replace(SMALL, force=0.0, torque=0.0)
    design = tune(uncertainty=box, bound="layer", scenarios=on_path, allow_saturation=True)
    assert design.layer is not None and design.layer.floored[2]
    assert all(rho > 0.0 for rho in design.gains.column("rho"))
    exact = UncertaintySpec(
        mass=0, inertia=0, torque_constant=0, armature_resistance=0, wheel_radius=0, force=0,
        torque=0,
    )  # fmt: skip
    nominal = tune(uncertainty=exact, bound="layer", scenarios=on_path, allow_saturation=True)
    # Nothing moves theta on the exact plant, and rho stays above 0 there too: with
    # rho = 0 the law would be the PD alone, not the one the proof covers.
    assert nominal.layer is not None and nominal.layer.floored[2]
    assert nominal.gains.column("rho")[2] > 0.0


def test_auto_reports_what_it_tried() -> None:
    design = tune(spec=PoleSpec(omega_n=4.0, zeta=1.0), uncertainty=SMALL)
    assert design.bound_used == "layer" and design.rejected == ()
    assert design.bound_reason == "auto: the first bound that certifies"
    given = tune(spec=PoleSpec(omega_n=4.0, zeta=1.0), uncertainty=SMALL, bound="layer")
    assert given.bound_reason == "given (--bound)" and given.rejected == ()


def test_the_readme_robot_says_which_bound_and_keeps_other_envelopes_apart() -> None:
    """The README's 4.2 kg, 12 V, 19:1 robot: the voltage bound diverges, auto says so."""
    from design.report import design_json, design_table

    robot = RobotParams(
        mass=4.2, inertia=0.05, body_radius=0.12, wheel_radius=0.029, torque_constant=0.0213,
        armature_resistance=4.1, gear_ratio=19, voltage_limit=12, encoder_ppr=512,
    )  # fmt: skip
    with pytest.raises(SpecError, match="of 12 V"):
        tune(robot)
    design = tune(robot, allow_saturation=True)
    assert design.bound_used == "layer"
    assert design.rejected[0][0] == "voltage"
    assert "the velocity envelope diverges" in design.rejected[0][1]
    data = design_json(design)
    assert data["bound_used"] == "layer" and data["certified"] is False
    assert len(data["voltage_needed"]) == 3 and data["voltage_limit"] == 12.0
    lines = design_table(design).splitlines()
    assert lines[0].startswith("not certified: the drives saturate")
    assert any("not used: voltage bound" in line for line in lines[:6])
    apart = lines.index("Voltage-range analysis on the reference envelope (not used)")
    assert all("over the voltage range" not in line for line in lines[:apart])
    assert any("over the voltage range" in line for line in lines[apart:])


def test_auto_reports_why_each_bound_failed() -> None:
    """Both bounds fail outright (an error bound no Phi meets): the line names both."""
    with pytest.raises(SpecError) as info:
        tune(error_bound=(1e-9, 1e-9, 1e-9))
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("layer bound: ") and "; voltage bound: " in message


def test_the_refusal_says_the_need_is_a_worst_case() -> None:
    with pytest.raises(SpecError) as info:
        tune(uncertainty=UncertaintySpec(force=100.0))
    message = str(info.value)
    assert "may need up to " in message and "V (worst case over the box) of 24 V" in message
    assert "voltage bound not certified" in message and "layer bound not certified" in message
