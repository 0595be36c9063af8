"""Fixed-point export in closed loop: campaign Monte Carlo, PIL on emulated Cortex-M, CLI."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from omni_toolbox.cli import cli
from omni_toolbox.codegen.fixed import fixed_law, operating_range
from omni_toolbox.codegen.fixed.checks.montecarlo import campaign_events
from omni_toolbox.codegen.fixed.checks.verify import operating_inputs
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default(robot=ROBOT)
TOOLS = all(shutil.which(t) for t in ("arm-none-eabi-gcc", "qemu-system-arm"))


@pytest.mark.slow
@pytest.mark.parametrize("parameters", ["baked", "vector"])
@pytest.mark.parametrize("scenario", ["line", "circle"])
def test_campaign_has_no_unintended_event(scenario: str, parameters: str) -> None:
    from omni_toolbox.codegen.fixed.lowering.parameters import parameter_box

    box = parameter_box("ismc", ROBOT, GAINS) if parameters == "vector" else None
    law = fixed_law("ismc", ROBOT, GAINS, operating_range(GAINS), parameters=box)
    run = campaign_events(law, ROBOT, GAINS, scenario=scenario, samples=1000, duration=1.0)
    assert run.plants == 1000 and run.steps == 1000
    assert run.events.unintended == 0, run.events.range
    assert run.events.rejected == 0
    assert run.events.intended["sat(s/Phi)"] > 0  # the loop did reach the layer's edge
    assert run.final_error < 5e-3


def _pil(tmp_path: Path, target: str, kind: str = "ismc"):
    from omni_toolbox.firmware import run_fixed_pil

    result = export_fixed(ROBOT, GAINS, tmp_path, kind=kind)
    ints, _ = operating_inputs(result.law, GAINS.column("kd"), 300, 2)
    return run_fixed_pil(result.law, result.directory, result.api, ints, target=target)


@pytest.mark.slow
@pytest.mark.skipif(not TOOLS, reason="needs gcc-arm-none-eabi and qemu-system-arm")
@pytest.mark.parametrize("target", ["cortex-m0", "cortex-m4f"])
def test_pil_agrees_bit_for_bit(tmp_path: Path, target: str) -> None:
    run = _pil(tmp_path, target)
    assert run.mismatches == 0
    assert 100 < run.instructions_per_step < 10_000
    assert run.flash_bytes > 520  # the table alone is 520 bytes


@pytest.mark.slow
@pytest.mark.skipif(not TOOLS, reason="needs gcc-arm-none-eabi and qemu-system-arm")
@pytest.mark.parametrize("kind", ["ismc", "pid"])
def test_cortex_m0_budget(tmp_path: Path, kind: str) -> None:
    from omni_toolbox.codegen.fixed.checks.verify import layer_inputs
    from omni_toolbox.firmware import run_fixed_pil

    result = export_fixed(ROBOT, GAINS, tmp_path, kind=kind)
    for inputs in (
        layer_inputs(result.law, GAINS.column("kd"), 20, 1),  # normal tracking
        operating_inputs(result.law, GAINS.column("kd"), 20, 2)[0],  # mostly saturated
    ):
        run = run_fixed_pil(result.law, result.directory, result.api, inputs, target="cortex-m0")
        assert run.mismatches == 0
        assert run.instructions_per_step <= 2000
        assert run.flash_bytes + run.helper_bytes <= 4096


def test_cli_export_fixed_verify(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        cli, ["export", "--real", "fixed", "--out", str(tmp_path), "--pose-range", "5", "--verify"]
    )
    assert result.exit_code == 0, result.output
    # The precise lowering: the fast one drifts 0.9 V over the default 10 s hold.
    assert "wrote omni_ismc (fixed, baked parameters, precise lowering)" in result.output
    assert "PASSED" in result.output
    assert "fixed point: max |dV| " in result.output and "50,000 random inputs" in result.output
    assert "|x|, |y| of pose and ref  <= 5 m" in (tmp_path / "omni_ismc.h").read_text()


def test_cli_export_fixed_vector(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        cli,
        [
            *("export", "--real", "fixed", "--parameters", "vector", "--parameter-range", "1.5"),
            *("--controller", "pid", "--out", str(tmp_path)),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "wrote omni_pid (fixed, vector parameters, precise lowering)" in result.output
    header = (tmp_path / "omni_pid.h").read_text()
    assert "p[24] mass           in [4, 9]" in header  # 6 kg / 1.5 and * 1.5
    assert "int omni_pid_set_parameters(" in header


def test_cli_warns_when_the_measured_error_is_above_target(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from omni_toolbox.codegen.fixed.checks import accuracy

    monkeypatch.setattr(accuracy, "VOLTAGE_TARGET", 1e-9)
    result = CliRunner().invoke(cli, ["export", "--real", "fixed", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    # The largest figure of the precise ISMC: its drift over the default 10 s hold.
    assert "warning: fixed point: the drift over 10 s of held inputs" in result.output
    assert "ABOVE" in (tmp_path / "omni_ismc.h").read_text()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--real", "fixed", "--parameter-range", "2"], "applies to --parameters vector only"),
        (["--parameter-range", "2"], "--parameter-range applies to --real fixed only"),
        (["--lowering", "precise"], "--lowering applies to --real fixed only"),
        (["--real", "fixed", "--parameters", "vector", "--parameter-range", "20"], "1.0<=x<=16.0"),
        (["--pose-range", "5"], "--pose-range applies to --real fixed only"),
        (["--real", "fixed", "--pose-range", "0"], "--pose-range"),
        (["--error-range", "1,1,1"], "--error-range applies to --real fixed only"),
        (["--real", "fixed", "--error-range", "0.5,0.5"], "3 comma-separated numbers"),
        (["--real", "fixed", "--velocity-range", "2,2,-1"], "--velocity-range must be 3 finite"),
        (["--real", "fixed", "--acceleration-range", "2,2,inf"], "--acceleration-range must"),
        (["--real", "fixed", "--error-range", "1,1,4"], "error: --error-range theta must be < pi"),
    ],
)
def test_cli_bad_fixed_options_exit_2(tmp_path: Path, args: list[str], message: str) -> None:
    result = CliRunner().invoke(cli, ["export", "--out", str(tmp_path / "x"), *args])
    assert result.exit_code == 2 and message in result.output
    assert "Traceback" not in result.output


def test_cli_declared_ranges_reach_the_header(tmp_path: Path) -> None:
    ranges = ["--error-range", "0.5,0.5,1", "--velocity-range", "2,2,8"]
    args = ["export", "--real", "fixed", "--out", str(tmp_path), *ranges]
    result = CliRunner().invoke(cli, [*args, "--acceleration-range", "3,3,30"])
    assert result.exit_code == 0, result.output
    header = (tmp_path / "omni_ismc.h").read_text()
    assert "|e| (x, y, theta)         <= 0.5, 0.5, 1 m, m, rad" in header
    assert "|P_w'|, |P_des'|          <= 2, 2, 8 m/s" in header
    assert "|P_des''|                 <= 3, 3, 30 m/s^2" in header


def test_make_lib_builds_a_static_library(tmp_path: Path) -> None:
    import subprocess

    result = export_fixed(ROBOT, GAINS, tmp_path)
    subprocess.run(["make", "-s", "lib"], cwd=tmp_path, check=True, capture_output=True)
    assert (tmp_path / "libomni_ismc.a").exists()
    subprocess.run(["make", "-s", "clean"], cwd=tmp_path, check=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in result.files)
    assert np.isfinite(result.law.integral_bounds).all()


@pytest.mark.slow
@pytest.mark.skipif(not TOOLS, reason="needs gcc-arm-none-eabi and qemu-system-arm")
@pytest.mark.parametrize("kind", ["ismc", "pid"])
def test_closed_loop_on_target_agrees_with_host(tmp_path: Path, kind: str) -> None:
    from omni_toolbox.firmware import closed_loop_pil

    result = export_fixed(ROBOT, GAINS, tmp_path, kind=kind)
    difference = closed_loop_pil(
        result.law,
        result.directory,
        result.api,
        ROBOT,
        GAINS,
        scenario="circle",
        target="cortex-m0",
    )
    assert difference <= 1e-5  # measured: 0 (bit for bit)


@pytest.mark.slow
@pytest.mark.skipif(not TOOLS, reason="needs gcc-arm-none-eabi and qemu-system-arm")
def test_cli_pil_fixed(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        cli, ["export", "--real", "fixed", "--out", str(tmp_path), "--pil", "cortex-m0"]
    )
    assert result.exit_code == 0, result.output
    row = next(line for line in result.output.splitlines() if line.strip().startswith("cortex-m0"))
    tracking, random = (float(v) for v in row.split()[1:3])
    assert tracking <= 2000 and random <= 2000 and row.rstrip().endswith("ok")
