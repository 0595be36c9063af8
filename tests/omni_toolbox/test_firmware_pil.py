"""Processor in the loop: exports built for emulated Cortex-M, compared with host and Python.

The host harness is checked against independent Python (the controller of
:mod:`omni_toolbox.control` and the NumPy plant of :mod:`omni_toolbox.model`), so
that target-host agreement means agreement with the law. Skipped, naming the Debian
packages, where the cross tools are absent.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox import model
from omni_toolbox.codegen import ExportResult, export_controller
from omni_toolbox.control import make_controller
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.firmware import (
    PIL_LIMITS,
    TARGETS,
    emulator,
    harness,
    run_pil,
    step_profile,
    toolchain,
)
from omni_toolbox.firmware.pil import build_images, prepare, run_host
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import SCENARIOS
from omni_toolbox.trajectories import reference_matrix

from .test_firmware import TOOLS_MISSING

pytestmark = pytest.mark.skipif(TOOLS_MISSING is not None, reason=TOOLS_MISSING or "")

ROBOT = RobotParams.default()
GAINS = Gains.default()


@pytest.fixture(scope="module")
def float_ismc(tmp_path_factory: pytest.TempPathFactory) -> ExportResult:
    return export_controller(ROBOT, GAINS, tmp_path_factory.mktemp("f"), real="float")


@pytest.fixture(scope="module")
def double_ismc(tmp_path_factory: pytest.TempPathFactory) -> ExportResult:
    return export_controller(ROBOT, GAINS, tmp_path_factory.mktemp("d"))


def _python_loop(kind: str, name: str) -> np.ndarray:
    """Position errors of the Python controller on the NumPy plant of eq. (9) (RK4, held)."""
    scenario = SCENARIOS[name]
    h = GAINS.sample_time
    steps = round(scenario.duration / h) + 1
    refs = reference_matrix(scenario.trajectory, np.arange(steps) * h)
    controller = make_controller(kind, ROBOT, GAINS)  # type: ignore[arg-type]
    x = np.concatenate([scenario.initial_pose, np.zeros(3)])[None, :]
    errors = np.empty((steps, 2))

    def f(state: np.ndarray, u: np.ndarray) -> np.ndarray:
        return model.state_derivative(ROBOT, state, u)

    for k in range(steps):
        ref = refs[k][None, :]
        errors[k] = ref[0, :2] - x[0, :2]
        if k == 0:
            controller.reset(x[:, :3], x[:, 3:], ref)
        u = controller.step(k * h, x[:, :3], x[:, 3:], ref[:, :3], ref[:, 3:6], ref[:, 6:]).voltage
        k1 = f(x, u)
        k2 = f(x + 0.5 * h * k1, u)
        k3 = f(x + 0.5 * h * k2, u)
        k4 = f(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return errors


@pytest.mark.parametrize(("kind", "parametric"), [("ismc", False), ("pid", False), ("ismc", True)])
def test_host_harness_agrees_with_python(tmp_path: Path, kind: str, parametric: bool) -> None:
    """The harness's record layout and its plant are the law's and eq. (9)'s (and the
    parameter-vector state's initial value is the design)."""
    result = export_controller(
        ROBOT,
        GAINS,
        tmp_path / "export",
        kind=kind,  # type: ignore[arg-type]
        parametric=parametric,
    )
    inputs = harness.operating_inputs(500, result.spec.n_state, seed=1)
    prepare(tmp_path / "host", result, inputs, ("line",))
    host = run_host(tmp_path / "host", result, scenarios=("line",))
    n_x = result.spec.n_state
    controller = make_controller(kind, ROBOT, GAINS)  # type: ignore[arg-type]
    output, x_next = controller.advance(
        inputs[:, :n_x],
        inputs[:, n_x : n_x + 3],
        inputs[:, n_x + 3 : n_x + 6],
        inputs[:, n_x + 6 :],
    )
    np.testing.assert_allclose(host.steps.voltage, output.voltage, rtol=0, atol=1e-10)
    np.testing.assert_allclose(host.steps.s, output.s, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(host.steps.x_next, x_next, rtol=1e-10, atol=1e-12)
    assert np.all(host.steps.status == 0)
    (loop,) = host.loops
    np.testing.assert_allclose(loop, _python_loop(kind, "line"), rtol=0, atol=1e-9)
    assert np.hypot(*loop[-1]) < 1e-3


def test_m4f_float_pil_passes_with_the_figures(
    float_ismc: ExportResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    report = run_pil(float_ismc, ["cortex-m4f"])
    (row,) = report.results
    assert report.passed and row.passed, report.format()
    assert row.samples == 10_000 and row.fault_samples == 100
    assert row.max_voltage_difference <= PIL_LIMITS["float"]["voltage"]
    assert 150 < row.instructions_per_step < 1_000
    assert 0 < row.stack_bytes <= row.stack_bytes_measured < 1_024
    # The export's own cos/sin reduction serves every heading it accepts: no libm trig.
    assert 500 < row.text_bytes < 8_192 and row.libm_bytes == 0
    # The image keeps the step, the reset and the law of the object, not CasADi's extras.
    assert 0 < row.linked_bytes <= row.text_bytes + row.data_bytes
    assert list(scratch.iterdir()) == []  # build directories and traces removed


def test_profile_accounts_for_every_counted_instruction(float_ismc: ExportResult) -> None:
    """Tracing by address sums to the line count of the same builds (16 inputs both)."""
    (row,) = run_pil(float_ismc, ["cortex-m4f"], samples=16, count_samples=16).results
    profile = step_profile(float_ismc, "cortex-m4f", count_samples=16)
    assert sum(profile.values()) == pytest.approx(row.instructions_per_step, abs=1e-9)
    assert profile[f"{float_ismc.api}_step"] > 0.9 * row.instructions_per_step
    # cos and sin of the heading share one reduction in the export: no libm trig runs.
    assert not {"sinf", "cosf", "__ieee754_rem_pio2f"} & set(profile)


def test_fail_safe_on_the_target(float_ismc: ExportResult, tmp_path: Path) -> None:
    """On the Cortex-M0 (soft float), a NaN or an infinity in any measurement or reference
    gives 0 V, s = 0, the state unchanged and the header's input error code."""
    header = float_ismc.header.read_text()
    if not harness.returns_status(float_ismc):
        pytest.fail("the exported step returns no status")
    code = re.search(rf"#define {float_ismc.spec.macro}_ERR_INPUT (\d+)", header)
    assert code is not None
    n_x = float_ismc.spec.n_state
    inputs = harness.fault_inputs(24, n_x, seed=5)
    target = TARGETS["cortex-m0"]
    prepare(tmp_path, float_ismc, inputs, ("line",))
    images = build_images(tmp_path, float_ismc, target, inputs[:2], optimization="-O2", flags=())
    emulator.run_image(images.pil, target, cwd=tmp_path)
    out = harness.read_steps(tmp_path, float_ismc)
    assert np.all(out.voltage == 0) and np.all(out.s == 0)
    np.testing.assert_array_equal(out.x_next, inputs[:, :n_x].astype(np.float32))
    assert np.all(out.status == int(code.group(1)))


@pytest.mark.slow
def test_all_targets_float_pil(float_ismc: ExportResult) -> None:
    report = run_pil(
        float_ismc, ["cortex-m4f", "cortex-m3", "cortex-m0", "cortex-m4f"], count_samples=16
    )
    assert [r.target.name for r in report.results] == ["cortex-m4f", "cortex-m3", "cortex-m0"]
    assert report.passed, report.format()
    m4f, m3, m0 = report.results
    # Soft float costs instructions: the M0 has no FPU and a smaller instruction set.
    assert m4f.instructions_per_step < m3.instructions_per_step < m0.instructions_per_step


@pytest.mark.slow
def test_double_pil_on_m4f_and_m0(double_ismc: ExportResult) -> None:
    report = run_pil(double_ismc, ["cortex-m4f", "cortex-m0"], samples=3_000, count_samples=8)
    assert report.passed, report.format()
    assert all(r.max_voltage_difference <= PIL_LIMITS["double"]["voltage"] for r in report.results)


@pytest.mark.slow
def test_parametric_pid_pil(tmp_path: Path) -> None:
    result = export_controller(
        ROBOT, GAINS, tmp_path, kind="pid", prefix="rb2", real="float", parametric=True
    )
    report = run_pil(result, ["cortex-m3"], samples=3_000)
    assert report.passed, report.format()


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"targets": ["cortex-a9"]}, "pil target must be one of"),
        ({"targets": []}, "at least one target"),
        ({"samples": 0}, "samples must be an integer >= 1"),
        ({"count_samples": 1.5}, "count_samples must be an integer >= 1"),
        ({"optimization": "-O9"}, "optimization must be one of -O2, -Os, -O3"),
        (
            {"scenarios": ("line", "spiral")},
            "scenarios must be names in line, circle, got 'spiral'",
        ),
    ],
)
def test_bad_options(float_ismc: ExportResult, options: dict[str, object], match: str) -> None:
    arguments: dict[str, object] = {"targets": ["cortex-m4f"], **options}
    with pytest.raises(ParameterError, match=match):
        run_pil(float_ismc, **arguments)  # type: ignore[arg-type]


def test_a_failing_tool_is_one_line(
    float_ismc: ExportResult, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(toolchain, "COMMON_FLAGS", ("-std=c99", "-mno-such-flag"))
    with pytest.raises(toolchain.ToolchainError, match=r"arm-none-eabi-gcc failed \(exit 1\)"):
        run_pil(float_ismc, ["cortex-m4f"], samples=10)
