"""``omni-toolbox export --pil``: the table, ``--json``, bad input and missing tools exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.app.cli import cli
from omni_toolbox.firmware import DEBIAN_PACKAGES, toolchain

from .test_firmware import TOOLS_MISSING

needs_tools = pytest.mark.skipif(TOOLS_MISSING is not None, reason=TOOLS_MISSING or "")


def _invoke(*args: str):
    return CliRunner().invoke(cli, ["export", *args])


@needs_tools
def test_pil_json_per_target(tmp_path: Path) -> None:
    result = _invoke(
        "--real", "float", "--out", str(tmp_path / "e"), "--pil", "cortex-m4f", "--json"
    )
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)  # the export's own lines went to stderr
    assert "wrote omni_ismc (float)" in result.stderr
    assert record["api"] == "omni_ismc" and record["passed"] is True
    (target,) = record["targets"]
    assert target["target"] == "cortex-m4f" and target["board"] == "mps2-an386"
    for key in ("text_bytes", "stack_bytes"):
        assert isinstance(target[key], int) and target[key] > 0
    assert 0 < target["instructions_per_step"] < 1_000
    assert 0 <= target["max_voltage_difference"] <= 1e-4
    assert 0 <= target["closed_loop_max_difference_m"] <= 1e-5
    assert target["passed"] is True


@needs_tools
@pytest.mark.slow
def test_pil_table_for_two_targets(tmp_path: Path) -> None:
    out = str(tmp_path)
    result = _invoke("--real", "float", "--out", out, "--pil", "cortex-m4f", "--pil", "cortex-m3")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0] == f"wrote omni_ismc (float) to {out}:"
    rows = [line.split() for line in lines if line.startswith("  cortex-")]
    assert [(r[0], r[1], r[-1]) for r in rows] == [
        ("cortex-m4f", "mps2-an386", "ok"),
        ("cortex-m3", "mps2-an385", "ok"),
    ]
    assert lines[-1] == "  => PASSED"


def test_missing_tools_exit_2_naming_the_packages_before_writing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(toolchain.shutil, "which", lambda name: None)
    result = _invoke("--out", str(tmp_path / "e"), "--pil", "cortex-m4f")
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.splitlines()
    assert line.startswith("error: processor-in-the-loop needs arm-none-eabi-gcc")
    assert all(package in line for package in DEBIAN_PACKAGES)
    assert not (tmp_path / "e").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--json"], "error: --json needs --pil TARGET"),
        (["--pil", "cortex-a9"], "Invalid value for '--pil'"),
    ],
)
def test_bad_pil_options_exit_2(args: list[str], message: str, tmp_path: Path) -> None:
    result = _invoke("--out", str(tmp_path / "e"), *args)
    assert result.exit_code == 2, result.output
    assert message in result.stderr and len(result.stderr.splitlines()) == 1
