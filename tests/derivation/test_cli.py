"""``omni-toolbox derive`` (omni_toolbox/cli/derive.py) with click's CliRunner and a subprocess."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox import model as numeric
from omni_toolbox.cli import cli


def invoke(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli, ["derive", *args])
    return result.exit_code, result.stdout, result.stderr


def test_prints_numbered_equations() -> None:
    code, out, _ = invoke()
    assert code == 0
    for number in range(1, 10):
        assert f"\n({number}) " in out


def test_check_reports_each_equation() -> None:
    code, out, _ = invoke("--check", "--samples", "2")
    assert code == 0, out
    lines = out.splitlines()
    for number in (*range(1, 10), 23, 49, 52):
        assert f"({number}) ok" in lines
    assert "FAILED" not in out
    assert any(line.strip().startswith("proof   ok") for line in lines)
    assert any(line.strip().startswith("numeric ok") for line in lines)


def test_check_four_wheels() -> None:
    code, out, _ = invoke("--check", "--wheel-angles", "45,135,225,315", "--samples", "2")
    assert code == 0, out
    assert "(9) ok" in out.splitlines()
    assert "pi/4" in out.splitlines()[0]


def test_check_fails_naming_the_equation(monkeypatch: pytest.MonkeyPatch) -> None:
    original = numeric.dynamics_matrices

    def wrong(params, theta):  # type: ignore[no-untyped-def]
        damping, input_matrix = original(params, theta)
        return damping * 1.01, input_matrix

    monkeypatch.setattr(numeric, "dynamics_matrices", wrong)
    code, out, err = invoke("--check", "--samples", "2")
    assert code == 1
    assert "(9) FAILED" in out.splitlines()
    assert "A_w = omni_toolbox.model" in out
    assert "equation(s) (9)" in err


def test_writes_latex_and_markdown(tmp_path: Path) -> None:
    latex, markdown = tmp_path / "eqs.tex", tmp_path / "eqs.md"
    code, out, _ = invoke("--latex", str(latex), "--markdown", str(markdown))
    assert code == 0
    assert f"wrote {latex}" in out and f"wrote {markdown}" in out
    assert r"\tag{9}" in latex.read_text() and r"\tag{5}" in markdown.read_text()


@pytest.mark.parametrize(
    ("angles", "message"),
    [
        ("0,ninety,180", "wheel angle 2 'ninety'"),
        ("0,180,0", "rank-deficient"),
        ("0,90", "at least 3"),
    ],
)
def test_bad_wheel_angles_are_user_errors(angles: str, message: str) -> None:
    code, _, err = invoke("--wheel-angles", angles)
    assert code == 2
    assert err.startswith("error: ") and message in err
    assert "Traceback" not in err


def test_import_stays_light() -> None:
    """Importing omni_toolbox and the derive command module must not import SymPy."""
    code = (
        "import sys, omni_toolbox, omni_toolbox.cli, omni_toolbox.app.cli.derive; "
        "assert 'sympy' not in sys.modules, 'sympy imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_check_outside_the_repository(tmp_path: Path) -> None:
    """A fresh interpreter outside the repository (no cwd on sys.path), like the console script."""
    code = "from omni_toolbox.cli import main; main(['derive', '--check', '--samples', '1'])"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, check=False
    )
    assert result.returncode == 0, result.stderr
    assert "(9) ok" in result.stdout.splitlines()
