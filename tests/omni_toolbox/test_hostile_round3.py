"""Hostile input, round three (issue 24): the export's tools, names, options and output.

Missing or broken tools are set up by pointing PATH at a folder of ``tmp_path``
holding links to the real tools and fake ones (a cross compiler that fails, a
QEMU that exits at once): each must end with exit status 2 and one ``error:``
line naming the tool and its Debian package, no temporary file, nothing written.
Then ``--prefix`` against C99's 31 characters of an external name (an oracle:
the symbols ``nm`` finds in the compiled export), the fixed-point ``--pil
--json``, and the range options named as typed.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.app.cli import cli
from omni_toolbox.firmware import DEBIAN_PACKAGES

from .test_firmware import TOOLS_MISSING

needs_tools = pytest.mark.skipif(TOOLS_MISSING is not None, reason=TOOLS_MISSING or "")
needs_cc = pytest.mark.skipif(
    shutil.which("cc") is None or shutil.which("nm") is None, reason="no cc or nm"
)

_TOOLS = (
    "arm-none-eabi-gcc",
    "arm-none-eabi-size",
    "arm-none-eabi-nm",
    "qemu-system-arm",
    "cc",
    "make",
)


def _export(*args: str):
    return CliRunner().invoke(cli, ["export", *args])


def _tool_folder(tmp_path: Path, *, drop: tuple[str, ...] = (), fake: dict[str, str]) -> Path:
    """A PATH folder: links to the real tools but ``drop``, and ``fake`` name -> sh script."""
    folder = tmp_path / "bin"
    folder.mkdir()
    for tool in _TOOLS:
        real = shutil.which(tool)
        if real is not None and tool not in drop and tool not in fake:
            (folder / tool).symlink_to(real)
    for tool, script in fake.items():
        path = folder / tool
        path.write_text(f"#!/bin/sh\n{script}\n")
        path.chmod(0o755)
    return folder


def _one_error(result) -> str:
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    (line,) = result.stderr.splitlines()
    assert line.startswith("error: ")
    return line


# -- --verify and --pil without their tools ---------------------------------------------------


@pytest.mark.parametrize("real", ["float", "double", "fixed"])
def test_verify_without_cc_is_exit_2_naming_the_compiler_and_package(
    real: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PATH", str(_tool_folder(tmp_path, drop=("cc",), fake={})))
    result = _export("--real", real, "--verify", "--out", str(tmp_path / "e"))
    line = _one_error(result)
    assert line == (
        "error: --verify needs the C compiler 'cc', not found on PATH; install the Debian"
        " package gcc (apt-get install gcc)"
    )
    assert not (tmp_path / "e").exists()  # refused before anything was written


def test_verify_without_make_names_make(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    if shutil.which("cc") is None:
        pytest.skip("no cc")
    monkeypatch.setenv("PATH", str(_tool_folder(tmp_path, drop=("make",), fake={})))
    line = _one_error(_export("--real", "float", "--verify", "--out", str(tmp_path / "e")))
    assert "'make'" in line and "Debian package make" in line


def test_pil_without_cc_names_the_host_compiler_not_the_arm_packages(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(
        "PATH",
        str(
            _tool_folder(
                tmp_path,
                drop=("cc",),
                fake={
                    tool: "exit 0" for tool in _TOOLS if tool != "cc" and shutil.which(tool) is None
                },
            )
        ),
    )
    line = _one_error(_export("--pil", "cortex-m3", "--out", str(tmp_path / "e")))
    assert "host C compiler 'cc'" in line and "Debian package gcc" in line
    assert not any(package in line for package in DEBIAN_PACKAGES)
    assert not (tmp_path / "e").exists()


def test_a_broken_cross_compiler_is_not_reported_as_missing_newlib(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    broken = "echo 'arm-none-eabi-gcc: fatal error: cannot execute cc1' >&2; exit 1"
    fake = {"arm-none-eabi-gcc": broken}
    fake.update({t: "exit 0" for t in _TOOLS[1:4] if shutil.which(t) is None})
    monkeypatch.setenv("PATH", str(_tool_folder(tmp_path, fake=fake)))
    line = _one_error(_export("--pil", "cortex-m3", "--out", str(tmp_path / "e")))
    assert line == (
        "error: arm-none-eabi-gcc does not run (exit 1: arm-none-eabi-gcc: fatal error: cannot"
        " execute cc1); reinstall the Debian package gcc-arm-none-eabi"
    )


@needs_tools
@pytest.mark.slow
@pytest.mark.parametrize(("real", "written"), [("float", "b2b.out"), ("fixed", "outputs.bin")])
def test_a_qemu_that_exits_without_running_is_one_line_without_temporary_files(
    real: str, written: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake = _tool_folder(tmp_path, fake={"qemu-system-arm": "exit 0"})
    monkeypatch.setenv("PATH", f"{fake}{os.pathsep}{os.environ['PATH']}")  # cc finds as, ld
    result = _export("--real", real, "--pil", "cortex-m3", "--out", str(tmp_path / "e"))
    assert result.exit_code == 2, result.output
    last = result.stderr.splitlines()[-1]
    assert re.fullmatch(
        rf"error: qemu-system-arm -M mps2-an385 exited without running \S+\.elf \(it wrote no"
        rf" {re.escape(written)}\); check that qemu-system-arm runs \(Debian package"
        r" qemu-system-arm\)",
        last,
    ), last
    assert "/tmp" not in result.stderr and "omni-" not in last


# -- --prefix and C99's 31 characters -----------------------------------------------------------


@pytest.mark.parametrize(
    ("controller", "parameters", "longest"),
    [("ismc", "baked", 20), ("pid", "baked", 21), ("ismc", "vector", 11), ("pid", "vector", 12)],
)
def test_prefix_one_character_too_long_is_refused_naming_the_maximum(
    controller: str, parameters: str, longest: int, tmp_path: Path
) -> None:
    prefix = "p" * (longest + 1)
    for real in ("double", "fixed"):
        result = _export(
            "--real", real, "--controller", controller, "--parameters", parameters,
            "--prefix", prefix, "--out", str(tmp_path / "e"),
        )  # fmt: skip
        line = _one_error(result)
        assert line.startswith(f"error: --prefix '{prefix}' ({longest + 1} characters) makes")
        assert f"above C99's 31; expected at most {longest} characters" in line
        assert not (tmp_path / "e").exists()


def _external_symbols(folder: Path) -> set[str]:
    symbols = set()
    for source in folder.glob("*.c"):
        obj = source.with_suffix(".o")
        subprocess.run(
            ["cc", "-std=c99", "-c", str(source), f"-I{folder}", "-o", str(obj)], check=True
        )
        listing = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True)
        for line in listing.stdout.splitlines():
            fields = line.split()
            if len(fields) == 3 and fields[1].isupper() and fields[1] != "U":
                symbols.add(fields[2])
    return symbols


@needs_cc
@pytest.mark.parametrize("real", ["float", pytest.param("fixed", marks=pytest.mark.slow)])
def test_the_longest_accepted_prefix_makes_external_names_of_31_characters(
    real: str, tmp_path: Path
) -> None:
    prefix = "q" * 11
    out = tmp_path / "e"
    result = _export(
        "--real", real, "--parameters", "vector", "--prefix", prefix, "--out", str(out)
    )
    assert result.exit_code == 0, result.output
    symbols = _external_symbols(out)
    assert f"{prefix}_ismc_set_parameters" in symbols
    assert max(len(name) for name in symbols) == 31


def test_the_prefix_help_states_the_rule() -> None:
    result = CliRunner().invoke(cli, ["export", "--help"], terminal_width=200)
    text = " ".join(result.output.split())
    assert "every external C name is at most 31 characters (C99): at most 20 characters" in text


# -- --pil --json of the fixed-point export -------------------------------------------------------


@needs_tools
@pytest.mark.slow
def test_fixed_pil_json_is_the_only_stdout(tmp_path: Path) -> None:
    result = _export(
        "--real", "fixed", "--pil", "cortex-m0", "--json", "--out", str(tmp_path / "e")
    )
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)  # nothing else on stdout
    assert "fixed point: max |dV|" in result.stderr
    assert record["api"] == "omni_ismc" and record["real"] == "fixed"
    (target,) = record["targets"]
    assert target["target"] == "cortex-m0" and target["board"] == "microbit"
    assert target["status_mismatches"] == 0 and target["passed"] is True
    assert 500 < target["instructions_per_step_random"] < 5_000
    assert 0 < target["text_bytes"] < 16_384
    assert 0 <= target["closed_loop_max_difference_m"] <= 1e-5


# -- the fixed-point ranges, named as typed -----------------------------------------------------

RANGE_CASES = [
    (["--pose-range", "0.001"], "error: --pose-range 0.001 m is below the x, y error range 0.5 m"),
    (["--pose-range", "5", "--error-range", "6,1,1"], "error: --pose-range 5 m is below"),
    (["--error-range", "100,100,3"], "error: --error-range x 100 m is above the pose range 10 m"),
    (["--error-range", "0.5,0.5,3.2"], "error: --error-range theta must be < pi rad"),
    (["--error-range", "1e-300,0.5,0.5"], "error: --error-range x 1e-300 m is below 256 LSBs"),
    (["--velocity-range", "1e6,1,1"], "error: --velocity-range x 1e+06 m/s is above 10 times"),
    (["--acceleration-range", "1e9,1,1"], "error: --acceleration-range x 1e+09 m/s^2 is above"),
    (["--acceleration-range", "1,1,1e9"], "error: --acceleration-range theta 1e+09 rad/s^2"),
    pytest.param(
        ["--parameters", "vector", "--parameter-range", "16"],
        "error: --parameter-range 16: the state error of the export measured",
        marks=pytest.mark.slow,  # 20 s: both lowerings measured
    ),
]


@pytest.mark.parametrize(("args", "start"), RANGE_CASES)
def test_a_bad_range_is_one_line_naming_the_option_as_typed(
    args: list[str], start: str, tmp_path: Path
) -> None:
    result = _export("--real", "fixed", *args, "--out", str(tmp_path / "e"))
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert errors == [result.stderr.splitlines()[-1]] and errors[0].startswith(start), errors
    assert "expected" in errors[0] or "must be" in errors[0]
    assert "fixed-point export" not in errors[0] and "_range" not in errors[0]
    assert not (tmp_path / "e").exists()


# -- a signal before main() handles signals ---------------------------------------------------

_REPO = Path(__file__).resolve().parents[2]


def _python(code: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(_REPO)}
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60
    )


@pytest.mark.parametrize(("name", "status"), [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_while_the_entry_point_imports_is_one_line(name: str, status: int) -> None:
    # The console script's start: its module imported, main() not yet called; the signal
    # lands while the subcommand's imports (NumPy, CasADi) would run.
    run = _python(
        "import sys; sys.argv[0] = '/usr/bin/omni-toolbox'\n"
        "import os, signal, omni_toolbox.app.cli\n"
        f"os.kill(os.getpid(), signal.{name})\n"
        "import casadi\n"
        "print('went on')\n"
    )
    assert run.returncode == status, run.stderr
    assert run.stderr == f"error: interrupted by {name}; nothing more was written\n"
    assert run.stdout == ""


def test_python_m_installs_them_too_and_a_library_import_does_not() -> None:
    run = _python(
        "import runpy, signal, sys\n"
        "import omni_toolbox.app.cli\n"
        "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)\n"
        "sys.argv = ['omni_toolbox', '--version']\n"
        "sys.modules.pop('omni_toolbox.app.cli'); sys.modules.pop('omni_toolbox._startup')\n"
        "try:\n"
        "    runpy.run_module('omni_toolbox', run_name='__main__', alter_sys=True)\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(signal.getsignal(signal.SIGTERM).__name__)\n"
    )
    assert run.returncode == 0, run.stderr
    library, entry = run.stdout.splitlines()[0], run.stdout.splitlines()[-1]
    assert library == "True"  # importing the module as a library leaves the handlers
    assert entry == "_stop_at_once"


@pytest.mark.parametrize(
    ("argv", "orig_argv", "expected"),
    [
        (["/usr/bin/omni-toolbox", "export"], ["python", "/usr/bin/omni-toolbox"], True),
        (["-m"], ["python3", "-m", "omni_toolbox", "export"], True),
        (["-m"], ["python3", "-X", "importtime", "-momni_toolbox"], True),
        (["-m"], ["python3", "-m", "pytest", "tests"], False),
        (["-c"], ["python3", "-c", "import omni_toolbox"], False),
        (["-c"], ["python3", "-W", "error", "-c", "-m omni_toolbox"], False),
        (["notebook.py"], ["python3", "notebook.py"], False),
        # A worker multiprocessing spawned for the program copies its argv, not its role.
        (
            ["/usr/bin/omni-toolbox", "app"],
            [
                "python3",
                "-B",
                "-c",
                "from multiprocessing.spawn import spawn_main; spawn_main()",
                "--multiprocessing-fork",
            ],
            False,
        ),
    ],
)
def test_only_the_program_start_is_an_entry_point(
    argv: list[str], orig_argv: list[str], expected: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    from omni_toolbox import _startup

    monkeypatch.setattr(sys, "argv", argv)
    monkeypatch.setattr(sys, "orig_argv", orig_argv)
    assert _startup.is_entry_point() is expected


# -- fixed point: the drift over a declared hold ------------------------------------------------


@pytest.fixture(scope="module")
def default_pid():
    from omni_toolbox.codegen.fixed.lowering.law import fixed_law
    from omni_toolbox.codegen.fixed.lowering.ranges import operating_range
    from omni_toolbox.gains import Gains
    from omni_toolbox.params import RobotParams

    robot, gains = RobotParams.default(), Gains.default()
    return fixed_law("pid", robot, gains, operating_range(gains)), robot, gains


def test_the_hold_runs_both_laws_step_by_step(default_pid, tmp_path: Path) -> None:
    # Oracle: the NumPy model and CasADi's own evaluation of the double law, one step at a
    # time, against the C harness and the compiled double stepper the export uses.
    import numpy as np

    from omni_toolbox.codegen.fixed.checks import accuracy, hold
    from omni_toolbox.codegen.fixed.checks.inputs import operating_inputs
    from omni_toolbox.codegen.fixed.export import _hold

    law, robot, gains = default_pid
    steps = 7
    ints, real = operating_inputs(law, gains.column("kd"), hold.HOLD_ROWS, 1)
    double = accuracy._double(law, robot, gains)
    x_fixed, x_double = ints[0], real[0]
    for _ in range(steps):
        x_fixed = law.evaluate_step(x_fixed, *ints[1:], None)[3]
        x_double = accuracy._clipped_state(law, np.asarray(double(x_double, *real[1:], None)[2]).T)
    dx = x_fixed / 2.0 ** np.asarray(law.state_fracs) - x_double
    expected = accuracy._state_effect(law, robot, gains)(x_double, *real[1:], None, dx).max()
    seconds = steps * gains.sample_time
    model = hold.measure_hold(law, robot, gains, seconds=seconds, engine="model")
    assert model.steps == steps and model.engine == "model"
    if shutil.which("cc") is not None:
        compiled = _hold(law, robot, gains, seconds)
        assert compiled.engine == "C"
        assert compiled.voltage == model.voltage  # the C is the model bit for bit
    # The worst over the hold is at least the drift at its end.
    assert model.voltage >= expected * (1 - 1e-9) > 0.0


def test_a_held_input_drifts_the_fast_pid_beyond_the_target(default_pid) -> None:
    from omni_toolbox.codegen.fixed.checks.accuracy import VOLTAGE_TARGET
    from omni_toolbox.codegen.fixed.export import _hold

    law, robot, gains = default_pid
    assert not law.precise
    drift = _hold(law, robot, gains, 10.0)
    assert drift.seconds == pytest.approx(10.0) and drift.rows == 200
    assert drift.voltage > VOLTAGE_TARGET  # measured 45 mV (the README's figure)


@pytest.mark.parametrize("controller", ["pid", "ismc"])
def test_the_header_states_the_drift_over_the_declared_hold(
    controller: str, tmp_path: Path
) -> None:
    result = _export("--real", "fixed", "--controller", controller, "--out", str(tmp_path / "e"))
    assert result.exit_code == 0, result.output
    header = (tmp_path / "e" / f"omni_{controller}.h").read_text()
    text = " ".join(line.strip(" */") for line in header.splitlines())
    match = re.search(r"worst over 200 inputs held 10 s: (\d+\.\d+) mV", text)
    assert match is not None, text
    assert float(match.group(1)) < 5.0 and "precise lowering" in result.output
    assert "below the 5 mV target on these inputs, the drift over 10 s of held inputs" in text
    assert f"worst over 200 inputs held 10 s: {match.group(1)} mV" in result.output


def test_the_fast_pid_held_too_long_warns_and_says_above(tmp_path: Path) -> None:
    result = _export(
        "--real", "fixed", "--controller", "pid", "--lowering", "fast", "--hold-duration",
        "2", "--out", str(tmp_path / "e"),
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    (warning,) = [line for line in result.stderr.splitlines() if "target" in line]
    assert re.fullmatch(
        r"warning: fixed point: the drift over 2 s of held inputs \d+\.\d\d mV is above the"
        r" 5 mV target with the fast lowering; try --lowering precise",
        warning,
    ), warning
    header = (tmp_path / "e" / "omni_pid.h").read_text()
    assert "ABOVE (narrow the declared ranges) the 5 mV target" in header


@pytest.mark.parametrize("value", ["0", "-1", "601", "nan", "inf"])
def test_a_bad_hold_duration_is_refused_before_writing(value: str, tmp_path: Path) -> None:
    result = _export("--real", "fixed", "--hold-duration", value, "--out", str(tmp_path / "e"))
    assert result.exit_code == 2 and "Traceback" not in result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and errors[0] == result.stderr.splitlines()[-1]
    assert errors[0].startswith("error: --hold-duration must be a duration in (0, 600] s")
    assert not (tmp_path / "e").exists()


# -- a campaign on export: what it found ------------------------------------------------------

CAMPAIGN = [
    (["--out", ""], "error: Invalid value for '--out': expected a folder name, got ''"),
    (["--out="], "error: Invalid value for '--out': expected a folder name, got ''"),
    (
        ["--real", "fixed", "--error-range", "1_0,1,1"],
        "error: --error-range must be 3 comma-separated numbers, got '1_0,1,1'",
    ),
    (
        ["--real", "fixed", "--parameters", "vector", "--parameter-range", "nan"],
        "error: --parameter-range must be a factor F in [1, 16], got nan",
    ),
    (
        ["--real", "fixed", "--hold-duration", "1e-9"],
        "error: --hold-duration 1e-09 s is shorter than one sample; expected at least the"
        " sample time 0.001 s",
    ),
    (
        ["--real", "float", "--hold-duration", "5"],
        "error: --hold-duration applies to --real fixed only, got --real float",
    ),
]


@pytest.mark.parametrize(("args", "start"), CAMPAIGN)
def test_export_campaign_is_refused_in_one_line_writing_nothing(
    args: list[str], start: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # an empty --out must not write into the current folder
    extra = [] if any(a.startswith("--out") for a in args) else ["--out", "e"]
    result = _export(*args, *extra)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and errors[0] == result.stderr.splitlines()[-1]
    assert errors[0].startswith(start), errors[0]
    assert list(tmp_path.iterdir()) == []


def test_a_pil_target_given_twice_runs_once(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from omni_toolbox.app.cli import export as export_cli

    seen: list[tuple[str, ...]] = []

    def stop(result: object, targets: tuple[str, ...]):
        seen.append(targets)
        raise SystemExit(0)

    monkeypatch.setattr("omni_toolbox.firmware.require_tools", lambda: None)
    monkeypatch.setattr("omni_toolbox.firmware.run_pil", stop)
    assert export_cli is not None
    monkeypatch.chdir(tmp_path)
    result = _export("--pil", "cortex-m3", "--pil", "cortex-m3", "--out", "e")
    assert result.exit_code == 0, result.output
    assert seen == [("cortex-m3",)]


@pytest.mark.parametrize(
    ("args", "start"),
    [
        (["--out", ""], "error: Invalid value for '--out': expected a folder name, got ''"),
        (["--scheduler", ""], "error: --scheduler must be a scheduler's address"),
        (["--scheduler", "  "], "error: --scheduler must be a scheduler's address"),
    ],
)
def test_robustness_campaign_is_refused_in_one_line_writing_nothing(
    args: list[str], start: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # an empty --out wrote the campaign into the current folder
    result = CliRunner().invoke(cli, ["robustness", "--samples", "2", *args])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and errors[0].startswith(start), result.stderr
    assert "simulating" not in result.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [["--out", ""], ["--out="]])
def test_design_refuses_an_empty_out_writing_nothing(
    args: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Path('') is the current folder: design --out '' wrote its 48 files into it.
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(cli, ["design", *args])
    assert result.exit_code == 2
    assert "Invalid value for '--out': expected a folder name, got ''" in result.stderr
    assert list(tmp_path.iterdir()) == []
