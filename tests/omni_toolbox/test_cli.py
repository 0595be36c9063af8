"""The command-line entry point: help, start-up weight, the robot command, error handling."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from click.testing import CliRunner

from omni_toolbox.app.cli import cli

REPO = Path(__file__).resolve().parents[2]


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "omni_toolbox", *args], capture_output=True, text=True, check=False
    )


def test_help_works_and_lists_robot() -> None:
    result = run("--help")
    assert result.returncode == 0, result.stderr
    assert "robot" in result.stdout
    assert "Commands:" in result.stdout


def test_import_stays_light() -> None:
    heavy = ("sympy", "casadi", "control", "matplotlib", "derivation", "design")
    code = (
        "import sys, omni_toolbox, omni_toolbox.model, omni_toolbox.trajectories, "
        "omni_toolbox.gains, omni_toolbox.app.cli; "
        f"print([m for m in {heavy!r} if m in sys.modules])"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "[]"


def test_robot_command_prints_model() -> None:
    result = CliRunner().invoke(cli, ["robot"])
    assert result.exit_code == 0, result.output
    assert "a_1 = -5.18372 1/s" in result.output
    assert "b_2 = 3.20423" in result.output


def test_robot_command_reads_a_file() -> None:
    result = CliRunner().invoke(
        cli, ["robot", "--robot", str(REPO / "examples/default_robot.toml")]
    )
    assert result.exit_code == 0, result.output


def test_bad_robot_file_exits_2_with_one_line(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text((REPO / "examples/default_robot.toml").read_text().replace("6.0", "-6.0", 1))
    result = run("robot", "--robot", str(path))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "mass must be a finite number > 0 kg, got -6.0" in lines[0]
    assert "Traceback" not in result.stderr


def test_unknown_key_exits_2(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text("mass = 6.0\nwheels = 3\n")
    result = run("robot", "--robot", str(path))
    assert result.returncode == 2
    assert "unknown key 'wheels'" in result.stderr


def test_unknown_command_exits_2() -> None:
    result = run("no-such-command")
    assert result.returncode == 2


def test_usage_errors_are_one_line() -> None:
    result = run("robot", "--theta", "abc")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "error: Invalid value for '--theta': 'abc' is not a valid float. "
        "(see 'omni-toolbox robot --help')"
    ]
