"""The super-twisting controller (``sta``) against its equations and Levant's property.

Oracles: the law written out in NumPy (``U = -K_p e - K_d e' - k_1 |s|^(1/2) sgn(s) + v``,
``v_{k+1} = v_k - T_s k_2 sgn(s_k)``), and the closed form of what the integral
``v`` must converge to under a constant load: ``s' = U_1 + d`` with
``d = -F / m`` (``e'' = U - F / m`` on the nominal model), so at rest on the
surface ``v = F / m`` on x and ``M / J`` on theta.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from omni_toolbox import laws, model
from omni_toolbox.app.cli import cli
from omni_toolbox.codegen import export_controller, verify_export
from omni_toolbox.control import SuperTwisting
from omni_toolbox.disturbances import ConstantLoad
from omni_toolbox.gains import Gains
from omni_toolbox.metrics import compute_metrics
from omni_toolbox.params import RobotParams
from omni_toolbox.prove import prove_export
from omni_toolbox.scenarios import scenario
from omni_toolbox.simulate import simulate

ROBOT = dataclasses.replace(RobotParams.default(), voltage_limit=1e4)
GAINS = Gains.default()
K1, K2 = laws.sta_gains(GAINS)


def _evaluate(function, *args):  # type: ignore[no-untyped-def]
    return [np.asarray(v, dtype=float).ravel() for v in function.call(list(args))]


def test_gains_follow_levants_rule() -> None:
    rate = np.array(GAINS.column("rho")) * np.sqrt(GAINS.column("kp"))  # L = rho omega_n
    np.testing.assert_allclose(K1, 1.5 * np.sqrt(rate))
    np.testing.assert_allclose(K2, 1.1 * rate)
    assert pytest.approx((22.0, 22.0, 220.0)) == K2  # rho 2, 2, 20 at omega_n 10
    # The law reads them from p: a different rho in p is a different k_1, k_2.
    other = dataclasses.replace(
        GAINS, axes=tuple(dataclasses.replace(a, rho=8.0) for a in GAINS.axes)
    )
    assert laws.sta_gains(other)[1] == pytest.approx((88.0, 88.0, 88.0))


def test_law_matches_the_super_twisting_equations() -> None:
    rng = np.random.default_rng(7)
    law = laws.law_function("sta", ROBOT, GAINS)
    kp, kd = np.array(GAINS.column("kp")), np.array(GAINS.column("kd"))
    for _ in range(5):
        pose, velocity = rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.1
        ref = rng.normal(size=9) * 0.1
        x = rng.normal(size=9) * 0.01
        voltage, s, x_next, e, e_dot, u = _evaluate(law, x, pose, velocity, ref)
        int_e, s0, v = x[:3], x[3:6], x[6:]
        expected_s = e_dot + kd * e + kp * int_e - s0  # eq. (49)
        np.testing.assert_allclose(s, expected_s, atol=1e-15)
        u1 = -np.array(K1) * np.sqrt(np.abs(s)) * np.sign(s) + v
        np.testing.assert_allclose(u, -kp * e - kd * e_dot + u1, atol=1e-12)
        damping, _ = model.dynamics_matrices(ROBOT, pose[2])
        command = model.input_allocation(ROBOT, pose[2]) @ (ref[6:9] - damping @ velocity - u)
        np.testing.assert_allclose(voltage, command, atol=1e-10)  # eq. (35), unsaturated
        ts = GAINS.sample_time
        np.testing.assert_allclose(x_next[:3], int_e + ts * e, atol=1e-15)
        np.testing.assert_array_equal(x_next[3:6], s0)
        np.testing.assert_allclose(x_next[6:], v - ts * np.array(K2) * np.sign(s), atol=1e-15)


def test_reset_starts_on_the_surface_with_no_integral() -> None:
    controller = SuperTwisting(ROBOT, GAINS)
    pose, velocity = np.array([0.1, -0.2, 0.3]), np.array([0.05, 0.0, -0.1])
    reference = np.array([0.0, 0.0, 0.0, 0.1, 0.2, 0.0, 0.0, 0.0, 0.0])
    controller.reset(pose, velocity, reference)
    assert controller.state is not None
    np.testing.assert_array_equal(controller.state[0, 6:], 0.0)  # v = 0
    out = controller.step(0.0, pose, velocity, reference[:3], reference[3:6], reference[6:])
    np.testing.assert_allclose(out.s, 0.0, atol=1e-15)  # eq. (22)


def test_the_integral_holds_while_the_drive_clips() -> None:
    robot = dataclasses.replace(ROBOT, voltage_limit=1.0)
    law = laws.law_function("sta", robot, GAINS)
    x = np.zeros(9)
    x[6:] = (0.1, -0.2, 0.3)
    ref = np.array([0.5, -0.3, 0.4, 0, 0, 0, 0, 0, 0])  # a large error: every axis clipped
    voltage, _, x_next, _, _, _ = _evaluate(law, x, np.array([0, 0, 0.3]), np.zeros(3), ref)
    assert np.max(np.abs(voltage)) == pytest.approx(1.0)
    np.testing.assert_array_equal(x_next[6:], x[6:])
    plain = laws.law_function("sta", robot, GAINS, anti_windup=False)
    _, s, x_plain, _, _, _ = _evaluate(plain, x, np.array([0, 0, 0.3]), np.zeros(3), ref)
    np.testing.assert_allclose(x_plain[6:], x[6:] - GAINS.sample_time * np.array(K2) * np.sign(s))


def test_under_a_constant_load_the_control_converges_to_the_load_and_s_to_zero() -> None:
    """On the surface with ``e, e' -> 0`` the logged ``U`` is ``v``, which must cancel the load."""
    robot = RobotParams.default()
    load = ConstantLoad(fx=3.0, fy=-2.0, m=0.05)
    run = simulate("sta", scenario("line"), robot=robot, gains=GAINS, disturbances=[load])
    last = slice(-1000, None)  # the last second
    expected = np.array([load.fx / robot.mass, load.fy / robot.mass, load.m / robot.inertia])
    np.testing.assert_allclose(np.mean(run.u[last], axis=0), expected, rtol=0.02)
    np.testing.assert_array_less(np.max(np.abs(run.s[last]), axis=0), [1e-4, 1e-4, 1e-3])
    np.testing.assert_array_less(np.max(np.abs(run.error[last]), axis=0), [1e-5, 1e-5, 1e-4])


def test_it_chatters_less_than_the_ismc_with_sgn() -> None:
    """The super-twisting ``U`` is continuous; the ISMC with ``Phi = 0`` (eq. (50)) is not."""
    robot = RobotParams.default()
    sgn = Gains(
        sample_time=GAINS.sample_time,
        axes=tuple(dataclasses.replace(a, phi=0.0) for a in GAINS.axes),  # type: ignore[arg-type]
    )
    case = scenario("circle")
    runs = {
        "sta": simulate("sta", case, robot=robot, gains=GAINS),
        "ismc sgn": simulate("ismc", case, robot=robot, gains=sgn),
    }
    chattering = {
        name: compute_metrics(r.t, r.error, r.voltage, r.voltage_limit).chattering
        for name, r in runs.items()
    }
    assert chattering["sta"] < 0.5 * chattering["ismc sgn"], chattering


@pytest.mark.slow
@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("parametric", [False, True], ids=["baked", "vector"])
def test_exported_c_matches_the_python_law(tmp_path: Path, real: str, parametric: bool) -> None:
    """Compiled by the system compiler, back to back and in the loop against Python."""
    result = export_controller(
        RobotParams.default(), GAINS, tmp_path, kind="sta", real=real, parametric=parametric
    )
    report = verify_export(result, samples=500, scenarios=("circle",), make=False)
    assert report.passed, report.format()
    assert "super-twisting" in result.header.read_text()


def test_fixed_point_refuses_it_in_one_line(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        cli, ["export", "--controller", "sta", "--real", "fixed", "--out", str(tmp_path / "c")]
    )
    assert result.exit_code == 2
    assert "--real fixed supports --controller ismc, pid, got --controller sta" in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "c").exists()  # refused before anything is written


def test_simulate_compares_it_beside_ismc(tmp_path: Path) -> None:
    csv = tmp_path / "runs.csv"
    result = CliRunner().invoke(
        cli,
        [
            *("simulate", "--scenario", "line"),
            *("--controller", "sta", "--controller", "ismc", "--csv", str(csv)),
        ],
    )
    assert result.exit_code == 0, result.output
    assert result.output.splitlines()[1].split() == ["sta", "ismc"]
    controllers = {line.split(",")[0] for line in csv.read_text().splitlines()[1:]}
    assert controllers == {"sta", "ismc"}


@pytest.mark.slow
@pytest.mark.skipif(
    any(shutil.which(tool) is None for tool in ("frama-c", "why3", "z3")),
    reason="frama-c, why3 and z3 (Debian frama-c-base why3 z3) prove the float export",
)
def test_float_export_is_proven_free_of_run_time_errors(tmp_path: Path) -> None:
    """Frama-C Eva under the header's contract: ``sqrt(|s|)`` and ``sgn`` included."""
    export_controller(RobotParams.default(), GAINS, tmp_path, kind="sta", real="float")
    proof = prove_export(tmp_path)
    assert proof.passed, proof.format()
    assert proof.alarm_count == 0
