"""The exported C against Python: back-to-back, reset semantics, software in the loop, builds.

The C is compiled once per precision (module-scoped fixtures) under
``-std=c99 -Wall -Wextra -Werror -pedantic -O2``; the oracles are the Python
controllers of :mod:`omni_toolbox.control`, eq. (22) (s = 0 after reset) and the
voltage limit.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox import laws
from omni_toolbox.codegen import export_controller, verify_export
from omni_toolbox.codegen.build import STRICT_FLAGS
from omni_toolbox.codegen.verify import (
    CompiledController,
    VerificationReport,
    compile_controller,
    random_inputs,
)
from omni_toolbox.control import make_controller
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default()


@pytest.fixture(scope="module", params=["double", "float"])
def report(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    real = request.param
    result = export_controller(ROBOT, GAINS, tmp_path_factory.mktemp(real), real=real)
    return verify_export(result, build_dir=tmp_path_factory.mktemp(f"build-{real}"))


@pytest.fixture(scope="module")
def ismc_double(tmp_path_factory: pytest.TempPathFactory) -> CompiledController:
    result = export_controller(ROBOT, GAINS, tmp_path_factory.mktemp("export"))
    return compile_controller(result, tmp_path_factory.mktemp("build"))


def test_every_check_passes(report: VerificationReport) -> None:
    assert report.passed, report.format()
    names = [c.name for c in report.checks]
    assert any(n.startswith("b2b step voltage") and "10000 inputs" in n for n in names)
    assert any(n.startswith("SIL line") for n in names) and any("SIL circle" in n for n in names)
    assert any(n.startswith("make check") for n in names)


def test_back_to_back_within_the_limits(report: VerificationReport) -> None:
    limit = 1e-12 if report.real == "double" else 1e-5
    for check in report.checks:
        if check.name.startswith("b2b") and check.limit is not None:
            assert check.value <= limit, check.line()
    # The inputs exercise both regimes of eq. (52) and the voltage limit.
    assert 0.1 < report.value("b2b share of saturated voltages") < 0.6
    assert 0.1 < report.value("b2b share of s inside the boundary layer") < 0.9


def test_software_in_the_loop_matches_python(report: VerificationReport) -> None:
    limit = 1e-9 if report.real == "double" else 1e-5
    for scenario in ("line", "circle"):
        assert report.value(f"SIL {scenario}: |e_C - e_simulator| (position)") <= limit
        assert report.value(f"SIL {scenario}: final position error") < 1e-5  # it tracks


def test_reset_makes_s_zero_and_voltages_respect_the_limit(ismc_double: CompiledController) -> None:
    _, pose, velocity, ref = random_inputs(300, 6, seed=5)
    states = ismc_double.states(len(pose))
    ismc_double.api_reset(states, pose, velocity, ref)
    voltage, s = ismc_double.api_step(states, pose, velocity, ref)
    np.testing.assert_allclose(s, 0.0, atol=1e-14)  # eq. (22)
    assert np.all(np.abs(voltage) <= ROBOT.voltage_limit)
    assert np.any(np.abs(voltage) == ROBOT.voltage_limit)  # some are clipped


def test_step_advances_the_state_like_the_python_controller(
    ismc_double: CompiledController,
) -> None:
    """Ten consecutive steps through the real API against ISMC.reset/step."""
    _, pose, velocity, ref = random_inputs(20, 6, seed=6)
    controller = make_controller("ismc", ROBOT, GAINS)
    controller.reset(pose, velocity, ref)
    states = ismc_double.states(len(pose))
    ismc_double.api_reset(states, pose, velocity, ref)
    rng = np.random.default_rng(7)
    for k in range(10):
        pose = pose + 1e-3 * rng.normal(size=pose.shape)
        out = controller.step(k * 1e-3, pose, velocity, ref[:, 0:3], ref[:, 3:6], ref[:, 6:9])
        voltage, s = ismc_double.api_step(states, pose, velocity, ref)
        np.testing.assert_allclose(voltage, out.voltage, rtol=0, atol=1e-12 * ROBOT.voltage_limit)
        np.testing.assert_allclose(s, out.s, rtol=1e-12, atol=1e-12)


def test_pid_back_to_back(tmp_path: Path) -> None:
    result = export_controller(ROBOT, GAINS, tmp_path / "pid", kind="pid")
    compiled = compile_controller(result, tmp_path / "build")
    x, pose, velocity, ref = random_inputs(3000, laws.state_size("pid"), seed=2)
    voltage, s, x_next = compiled.step(x, pose, velocity, ref)
    output, state = make_controller("pid", ROBOT, GAINS).advance(x, pose, velocity, ref)
    assert np.max(np.abs(voltage - output.voltage)) <= 1e-12 * ROBOT.voltage_limit
    np.testing.assert_allclose(s, x, rtol=0, atol=0)  # PID s is int e before the update
    np.testing.assert_allclose(x_next, state, rtol=1e-12, atol=1e-15)


def test_a_wrong_constant_fails_the_verification(tmp_path: Path) -> None:
    """The verification can fail: K_p of 100 changed to 101 in the generated C."""
    result = export_controller(ROBOT, GAINS, tmp_path / "export")
    text = result.source.read_text()
    assert "=100.;" in text
    result.source.write_text(text.replace("=100.;", "=101.;", 1))
    report = verify_export(result, samples=500, scenarios=(), make=False)
    assert not report.passed
    assert "FAIL" in report.format() and "FAILED" in report.format()


def test_a_failing_make_check_is_a_failed_check_with_the_example_verdict(tmp_path: Path) -> None:
    """The example's 1 mm threshold made 0: make check exits 1, verify records a failed
    check naming the example's final line; a stray file in the folder is not copied."""
    from omni_toolbox.codegen.verify import _make_check

    result = export_controller(ROBOT, GAINS, tmp_path / "export")
    main = result.directory / "example" / "main.c"
    main.write_text(main.read_text().replace("error < 1e-3", "error < 0.0"))
    (result.directory / "stray.c").write_text("this is not C\n")
    check = _make_check(result, tmp_path / "copy")
    assert not check.passed
    assert "make check failed, exit" in check.name
    assert "final position error" in check.name and "TOO LARGE" in check.name
    assert check.value == float("inf")  # within 1 mm, but make check failed
    assert not (tmp_path / "copy" / "stray.c").exists()


def test_make_builds_library_and_example(ismc_double: CompiledController, tmp_path: Path) -> None:
    shutil.copytree(ismc_double.result.directory, tmp_path, dirs_exist_ok=True)
    subprocess.run(["make", "-s"], cwd=tmp_path, check=True, capture_output=True)
    assert (tmp_path / "libomni_ismc.a").exists()
    run = subprocess.run(["./example/example"], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip().endswith(": ok")


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_cmake_configures_and_builds(tmp_path: Path) -> None:
    result = export_controller(ROBOT, GAINS, tmp_path / "export", real="float")
    report = verify_export(result, samples=200, scenarios=(), make=False, cmake=True)
    assert report.passed, report.format()
    assert report.value("cmake configure + build (0 = ok)") == 0.0
    build = tmp_path / "build"
    subprocess.run(
        ["cmake", "-S", str(result.directory), "-B", str(build)], check=True, capture_output=True
    )
    subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
    run = subprocess.run([str(build / "omni_ismc_example")], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout


FIRMWARE_WARNINGS = ("-Wmissing-prototypes", "-Wshadow", "-Wconversion", "-Wdouble-promotion")


@pytest.mark.parametrize("kind", ["ismc", "pid"])
@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("parametric", [False, True])
def test_compiles_under_stricter_firmware_warnings(
    kind: str, real: str, parametric: bool, tmp_path: Path
) -> None:
    result = export_controller(
        ROBOT,
        GAINS,
        tmp_path,
        kind=kind,
        real=real,
        parametric=parametric,  # type: ignore[arg-type]
    )
    command = ["cc", *STRICT_FLAGS, *FIRMWARE_WARNINGS, "-c", str(result.source), "-o", "/dev/null"]
    run = subprocess.run(command, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize("real", ["double", "float"])
def test_parametric_export_verifies(real: str, tmp_path: Path) -> None:
    result = export_controller(ROBOT, GAINS, tmp_path, real=real, parametric=True)  # type: ignore[arg-type]
    report = verify_export(result, samples=2000, scenarios=(), make=False)
    assert report.passed, report.format()


def test_four_wheel_robot_verifies(tmp_path: Path) -> None:
    """A non-symmetric layout (general A_w and B_w^+) through the whole verification."""
    angles = (0.0, 1.4, math.pi, 4.6)
    robot = RobotParams(**{**ROBOT.to_dict(), "wheel_angles": angles})
    result = export_controller(robot, GAINS, tmp_path)
    assert "#define OMNI_ISMC_N_WHEELS 4" in result.header.read_text()
    report = verify_export(result, samples=2000, scenarios=("line",))
    assert report.passed, report.format()


@pytest.mark.parametrize("real", ["double", "float"])
def test_sgn_law_compiles_and_matches_back_to_back(real: str, tmp_path: Path) -> None:
    # Phi = 0 is the discontinuous sgn of eq. (50); its guard 1/DBL_MIN once overflowed float.
    import dataclasses

    sgn = dataclasses.replace(
        GAINS, axes=tuple(dataclasses.replace(a, phi=0.0) for a in GAINS.axes)
    )
    result = export_controller(ROBOT, sgn, tmp_path / "ismc", kind="ismc", real=real)
    report = verify_export(result, scenarios=(), make=False)
    assert report.passed, report.format()
    compiled = compile_controller(result, tmp_path / "build")
    x = np.zeros((1, laws.state_size("ismc")))
    pose, velocity, ref = np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 9))
    voltage, s, _ = compiled.step(x, pose, velocity, ref)
    # On the reference, s = 0 and sgn(0) = 0: no switching voltage, and never NaN.
    assert np.all(np.isfinite(voltage)) and np.all(s == 0)
    np.testing.assert_allclose(voltage, 0.0, atol=1e-6)


def test_the_other_precision_is_reported_without_its_removed_directory(tmp_path: Path) -> None:
    from omni_toolbox.codegen import verify_precisions

    result = export_controller(ROBOT, GAINS, tmp_path / "export")
    own, other = verify_precisions(result, samples=200, scenarios=(), make=False)
    assert str(result.directory) in own.format()
    assert "a scratch export with the same inputs" in other.format()
    assert str(other.directory) not in other.format() and not other.directory.exists()
