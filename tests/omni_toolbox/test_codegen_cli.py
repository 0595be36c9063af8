"""``omni-toolbox export``: files written, gains used, bad input exits 2 with one line."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.cli import cli
from omni_toolbox.gains import AxisGains, Gains


def _invoke(*args: str):
    return CliRunner().invoke(cli, ["export", *args])


def test_export_writes_the_files(tmp_path: Path) -> None:
    result = _invoke("--out", str(tmp_path), "--prefix", "bot", "--controller", "pid")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "bot_pid.h").exists() and (tmp_path / "bot_pid.c").exists()
    assert "wrote bot_pid (double)" in result.output
    header = (tmp_path / "bot_pid.h").read_text()
    assert "design defaults (omni_toolbox.gains.Gains.default())" in header
    assert "kp_pid  = [300, 300, 300]" in header


def test_export_uses_the_gains_file(tmp_path: Path) -> None:
    default = Gains.default()
    axis = AxisGains(kp=64.0, kd=16.0, rho=1.0, phi=0.01, kp_pid=1.0, ki_pid=1.0, kd_pid=1.0)
    gains = Gains(sample_time=2e-3, axes=(axis, *default.axes[1:]))  # type: ignore[arg-type]
    path = tmp_path / "gains.toml"
    gains.to_toml(path)
    result = _invoke("--gains", str(path), "--out", str(tmp_path / "out"), "--real", "float")
    assert result.exit_code == 0, result.output
    header = (tmp_path / "out" / "omni_ismc.h").read_text()
    assert "kp      = [64, 100, 100]" in header and "T_s = 0.002 s" in header
    assert "#define OMNI_ISMC_SAMPLE_TIME 0.002f" in header
    assert f"gains      : file {path}" in header


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--prefix", "9lives"], "error: --prefix must be a C identifier"),
        (["--gains", "missing.toml"], "error: missing.toml: gains file not found"),
        (["--gains", "."], "error: .: gains file is a directory"),
        (["--out", "a_file"], "error: --out a_file: is a file; expected a folder"),
        (["--real", "half"], "Invalid value for '--real'"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    args: list[str], message: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("a_file").write_text("")
    result = CliRunner().invoke(cli, ["export", *args])
    assert result.exit_code == 2, result.output
    assert message in result.output
    if message.startswith("error:"):
        assert len(result.output.strip().splitlines()) == 1


def test_bad_gains_file_exits_2(tmp_path: Path) -> None:
    path = tmp_path / "gains.toml"
    path.write_text("sample_time = 0.001\n[x]\nkp = -1\n")
    result = _invoke("--gains", str(path), "--out", str(tmp_path / "out"))
    assert result.exit_code == 2
    assert result.output.startswith("error: ") and len(result.output.strip().splitlines()) == 1


@pytest.mark.slow
def test_verify_checks_double_and_float(tmp_path: Path) -> None:
    result = _invoke("--out", str(tmp_path), "--verify")
    assert result.exit_code == 0, result.output
    assert "verification of omni_ismc (double)" in result.output
    assert "verification of omni_ismc (float)" in result.output
    assert result.output.count("=> PASSED") == 2 and "FAIL" not in result.output


def test_verify_failure_exits_nonzero(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from omni_toolbox.codegen import verify as verify_module
    from omni_toolbox.codegen.verify import Check, VerificationReport

    def failing(result, **options):
        return [VerificationReport("omni_ismc", "double", tmp_path, (Check("x", 1.0, 0.0),))]

    monkeypatch.setattr(verify_module, "verify_precisions", failing)
    monkeypatch.setattr("omni_toolbox.codegen.verify_precisions", failing)
    result = _invoke("--out", str(tmp_path), "--verify")
    assert result.exit_code == 1
    assert "FAIL" in result.output
