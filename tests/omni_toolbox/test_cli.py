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
        "omni_toolbox.gains, omni_toolbox.app.cli, omni_toolbox.cli; "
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


def test_robot_command_reads_a_file(tmp_path: Path) -> None:
    # Not the default robot: an ignored --robot would print the default's a_1 = -5.18372.
    path = tmp_path / "robot.toml"
    path.write_text(
        "mass = 12.0\ninertia = 0.1\nbody_radius = 0.2\nwheel_radius = 0.04\n"
        "torque_constant = 0.03\nback_emf_constant = 0.02\ngear_ratio = 10\n"
        "armature_resistance = 5.0\n"
    )
    result = CliRunner().invoke(cli, ["robot", "--robot", str(path)])
    assert result.exit_code == 0, result.output
    # The closed forms of eq. (9) (docs/paper_equations.md) with the gear ratio g:
    # a_1 = -3 g^2 K_t K_b / (2 R_w^2 M R_a), b_2 = g K_t L / (R_w I_z R_a).
    g, kt, kb, rw, m, ra, inertia, L = 10, 0.03, 0.02, 0.04, 12.0, 5.0, 0.1, 0.2
    a_1 = -3 * g * kt * g * kb / (2 * rw**2 * m * ra)
    a_2 = -3 * g * kt * g * kb * L**2 / (rw**2 * inertia * ra)
    b_1 = g * kt / (2 * rw * m * ra)
    b_2 = g * kt * L / (rw * inertia * ra)
    assert "mass                 12.0" in result.output
    assert (
        f"a_1 = {a_1:.6g} 1/s, a_2 = {a_2:.6g} 1/s, b_1 = {b_1:.6g} (m/s^2)/V, "
        f"b_2 = {b_2:.6g} (rad/s^2)/V"
    ) in result.output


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


def test_help_texts_say_what_each_option_does() -> None:
    def helptext(*command: str) -> str:
        result = CliRunner().invoke(cli, [*command, "--help"], terminal_width=200)
        assert result.exit_code == 0, result.output
        return " ".join(result.output.split())

    for folder_command in ("design", "export", "robustness"):
        assert "Replace files in the output folder" in helptext(folder_command)
    for file_command in ("tune", "simulate", "derive"):
        assert "Replace an existing output file" in helptext(file_command)
    export = helptext("export")
    assert "--out DIRECTORY" in export
    assert "every external C name is at most 31 characters" in export
    robustness = helptext("robustness")
    assert "The paper's trajectory every sample tracks" in robustness
    assert "pid: the tuned PID" in robustness
    design = helptext("design")
    assert "With no spec and no --start: the best certified design" in design
    assert "Exit 0 when every check passed, 1 when" in design
    assert "--zeta defaults to 1 with it" in helptext("tune")
    envelope = "solved with Phi as a fixed point; the layer bound uses the reference speed alone"
    for command in ("tune", "design"):
        assert envelope in helptext(command)
