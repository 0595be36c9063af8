"""``omni-toolbox tune`` (omni_toolbox/app/cli/tune.py): table, JSON schema, gains file, errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.cli import cli
from omni_toolbox.gains import Gains

REQUIRED = (
    "kp", "kd", "rho", "phi", "delta", "kp_pid", "ki_pid", "kd_pid",
    "poles_continuous", "poles_discrete", "phase_margin_deg",
)  # fmt: skip


EXAMPLE = str(Path(__file__).resolve().parents[2] / "examples" / "uncertainty.toml")


def _run(*args: str, allow: bool = True):  # type: ignore[no-untyped-def]
    """``tune`` with ``--allow-saturation`` unless ``allow`` is false: the default robot's
    design is not certified (its drives saturate at the start of both paper scenarios)."""
    extra = ["--allow-saturation"] if allow and "--help" not in args else []
    return CliRunner().invoke(cli, ["tune", *args, *extra])


def test_json_is_one_object_with_the_documented_keys(tmp_path: Path) -> None:
    result = _run("--json", "--uncertainty", EXAMPLE)
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["sample_time"] == pytest.approx(1e-3)
    for key in REQUIRED:
        assert len(data[key]) == 3, key
    assert data["kp"] == pytest.approx([100.0, 100.0, 100.0])
    # Complex poles as [re, im] pairs: two continuous, three sampled (the delay adds one).
    flat = [part for pole in data["poles_continuous"][0] for part in pole]
    assert flat == pytest.approx([-10.0, 0.0, -10.0, 0.0], abs=1e-6)
    assert all(len(p) == 2 for p in data["poles_discrete"][0])
    assert len(data["poles_discrete"][0]) == 3
    assert data["gain_margin"] == [None, None, None]  # infinite: null
    assert data["equivalent_pid"]["kd"] == pytest.approx([120.0, 120.0, 120.0])


def test_every_json_key_is_documented() -> None:
    import design.report

    data = json.loads(_run("--json").output)
    doc = design.report.__doc__ or ""
    for key in data:
        assert f"``{key}``" in doc, key


@pytest.mark.parametrize(
    ("args", "key", "expected"),
    [
        (["--omega-n", "5", "--zeta", "0.7"], "kd", 7.0),
        (["--lqr-q", "400,0", "--lqr-r", "4"], "kp", 10.0),
        (["--crossover", "10", "--phase-margin", "60"], "kp", 50.0),
    ],
)
def test_each_spec_form_reaches_the_design(args: list[str], key: str, expected: float) -> None:
    result = _run(*args, "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)[key][0] == pytest.approx(expected, rel=1e-6)


def test_settling_time_form(tmp_path: Path) -> None:
    result = _run("--settling-time", "0.8", "--overshoot", "5", "--json")
    assert json.loads(result.output)["settling_time"][0] == pytest.approx(0.8, rel=2e-3)


def test_out_writes_a_gains_file_and_the_table_is_readable(tmp_path: Path) -> None:
    out = tmp_path / "gains.toml"
    result = _run("--out", str(out), "--sample-rate", "2000")
    assert result.exit_code == 0, result.output
    assert "delta (eq. (51))" in result.output and "theta" in result.output
    gains = Gains.from_toml(out)
    assert gains.sample_time == pytest.approx(5e-4)
    assert gains.column("kp") == pytest.approx((100.0, 100.0, 100.0))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--overshoot", "5"], "--overshoot needs --settling-time"),
        (["--omega-n", "5", "--zeta", "1", "--lqr-r", "1"], "give one spec form"),
        (["--omega-n", "abc", "--zeta", "1"], "'--omega-n': 'abc' is not a valid float"),
        (["--lqr-q", "1", "--lqr-r", "1"], "--lqr-q must be 2 comma-separated numbers"),
        (["--uncertainty", "nope.toml"], "nope.toml: uncertainty file not found"),
        (["--robot", "nope.toml"], "nope.toml: robot file not found"),
        (["--omega-n", "700", "--zeta", "1"], "above 0.2 of the Nyquist frequency"),
        (["--sample-rate", "0"], "--sample-rate must be a number in (0, 1e+06] Hz"),
        (["--error-bound", "1e-5,1e-5,1e-5"], "resolve with a sample rate"),
        (["--bogus"], "--bogus"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args: list[str], message: str) -> None:
    result = _run(*args)
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    assert lines[0].startswith("error: ") and message in lines[0]


def test_bad_uncertainty_key_is_named(tmp_path: Path) -> None:
    path = tmp_path / "u.toml"
    path.write_text("friction = 0.1\n")
    result = _run("--uncertainty", str(path))
    assert result.exit_code == 2
    assert "unknown key 'friction'" in result.output


def test_importing_omni_toolbox_does_not_import_design() -> None:
    code = "import sys, omni_toolbox; print('design' in sys.modules, 'control' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_every_json_key_is_in_the_command_help() -> None:
    data = json.loads(_run("--json").output)
    help_text = _run("--help").output
    keys = set(data) | set(data["pid"]) | set(data["equivalent_pid"])
    for key in keys:
        assert key in help_text, key


def test_bound_layer_is_tighter_and_reported() -> None:
    voltage = json.loads(_run("--json", "--bound", "voltage").output)
    layer = json.loads(_run("--json", "--bound", "layer").output)
    # Neither certifies the default robot; auto takes the smaller voltage need, the layer's.
    auto = json.loads(_run("--json").output)
    assert auto["phi"] == layer["phi"] and auto["bound_used"] == "layer"
    assert auto["rejected"][0][0] == "voltage"
    assert voltage["bound_method"] == "voltage" and voltage["delta_layer"] is None
    assert layer["bound_method"] == "layer"
    assert layer["delta"] == pytest.approx(layer["delta_layer"])
    assert all(a < b for a, b in zip(layer["phi"], voltage["phi"], strict=True))
    result = _run("--bound", "tight")
    assert result.exit_code == 2
    assert "'tight' is not one of 'auto', 'voltage', 'layer'" in result.output


SMALL_BOX = "mass = 0.05\ninertia = 0.05\ntorque_constant = 0.02\narmature_resistance = 0.05\n" + (
    "wheel_radius = 0.01\nforce = 1.0\ntorque = 0.1\n"
)


def test_drives_that_saturate_are_refused_in_one_line_with_exit_2(tmp_path: Path) -> None:
    robot = tmp_path / "v3.toml"
    from omni_toolbox.params import RobotParams

    RobotParams(**{**RobotParams.default().to_dict(), "voltage_limit": 3.0}).to_toml(robot)
    out = tmp_path / "g3.toml"
    result = _run("--robot", str(robot), "--out", str(out), allow=False)
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert "not certified: the drives saturate (wheel" in lines[0] and "of 3 V" in lines[0]
    assert "--allow-saturation" in lines[0]
    assert not out.exists()
    result = _run("--robot", str(robot), "--out", str(out))
    assert result.exit_code == 0, result.output
    assert result.output.startswith("not certified: the drives saturate")
    gains = Gains.from_toml(out)
    assert gains.certified is False and "of 3 V" in gains.certificate
    assert "certified = false" in out.read_text()


def test_a_certified_design_is_written_certified(tmp_path: Path) -> None:
    box = tmp_path / "small.toml"
    box.write_text(SMALL_BOX)
    out = tmp_path / "g.toml"
    args = ("--uncertainty", str(box), "--omega-n", "4", "--zeta", "1", "--out", str(out))
    result = _run(*args, "--json", allow=False)
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["certified"] is True and data["bound_used"] == "layer"
    assert max(data["voltage_needed"]) <= data["voltage_limit"] == 24.0
    assert len(data["authority"]) == 3 and len(data["error_bound"]) == 3
    assert Gains.from_toml(out).certified is True


def test_help_says_what_is_certified() -> None:
    help_text = _run("--help").output
    assert "--allow-saturation" in help_text
    assert "certified" in help_text and "voltage_limit" in help_text


def test_omega_n_alone_means_critical_damping() -> None:
    from omni_toolbox.app.cli.options import SPEC_FORMS, parse_spec

    names = [name for _, pair in SPEC_FORMS for name in pair]
    alone = parse_spec(dict.fromkeys(names) | {"omega_n": 4.0}, command="tune")
    assert (alone.omega_n, alone.zeta) == (4.0, 1.0)
    zeta_only = parse_spec(dict.fromkeys(names) | {"zeta": 0.7}, command="tune")
    assert (zeta_only.omega_n, zeta_only.zeta) == (10.0, 0.7)
