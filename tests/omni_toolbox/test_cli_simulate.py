"""``omni-toolbox simulate``: outputs, the metrics table and one-line errors."""

from __future__ import annotations

import csv
import dataclasses

import pytest
from click.testing import CliRunner

from omni_toolbox.app.cli import cli
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams


def invoke(*args: str):
    return CliRunner().invoke(cli, ["simulate", *args])


def test_default_compares_pid_and_ismc_and_writes_csv_and_plot(tmp_path) -> None:
    out_csv, out_png = tmp_path / "run.csv", tmp_path / "run.png"
    result = invoke(
        "--scenario", "line", "--duration", "1", "--csv", str(out_csv), "--plot", str(out_png)
    )
    assert result.exit_code == 0, result.output
    header = result.output.splitlines()[1].split()
    assert header == ["pid", "ismc"]
    assert "steady |e| (last 1 s) x [m]" in result.output
    assert "peak |e| after t >= 0.583 s x [m]" in result.output
    with out_csv.open() as stream:
        rows = list(csv.reader(stream))
    assert rows[0][:14] == [
        "controller", "t", "x", "y", "theta", "x_des", "y_des", "theta_des",
        "e_x", "e_y", "e_theta", "s_x", "s_y", "s_theta",
    ]  # fmt: skip
    assert rows[0][14:] == ["u_1", "u_2", "u_3"]
    assert {row[0] for row in rows[1:]} == {"pid", "ismc"}
    assert len(rows) == 1 + 2 * 1001
    assert out_png.stat().st_size > 10_000


def test_encoder_disturbance_and_plant_robot(tmp_path) -> None:
    plant = tmp_path / "true.toml"
    dataclasses.replace(RobotParams.default(), mass=7.0).to_toml(plant)
    out_csv = tmp_path / "enc.csv"
    result = invoke(
        "--scenario", "circle", "--controller", "smc", "--controller", "ismc",
        "--sensing", "encoder", "--velocity-estimate", "observer", "--plant-robot", str(plant),
        "--disturbance", "constant:fx=1", "--disturbance", "friction:viscous=0.2,coulomb=0.1",
        "--duration", "0.5", "--csv", str(out_csv),
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    header = out_csv.read_text().splitlines()[0].split(",")
    assert header[-3:] == ["x_meas", "y_meas", "theta_meas"]
    assert result.output.splitlines()[1].split() == ["smc", "ismc"]


def test_unstable_boundary_layer_is_reported(tmp_path) -> None:
    gains_file = tmp_path / "gains.toml"
    Gains.default(sample_time=1e-3).to_toml(gains_file)
    result = CliRunner().invoke(
        cli,
        ["simulate", "--scenario", "line", "--gains", str(gains_file), "--sample-rate", "40",
         "--duration", "0.5"],
    )  # fmt: skip
    assert result.exit_code == 0
    assert "T_s rho / Phi = 2.5 >= 2" in result.output
    assert "designed for T_s = 0.001 s" in result.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--disturbance", "wind:fx=1"], "error: --disturbance 'wind:fx=1': unknown kind 'wind'"),
        (["--disturbance", "step:fx=1"], "missing key 't' for step"),
        (["--robot", "missing.toml"], "error: missing.toml: robot file not found"),
        (["--gains", "missing.toml"], "error: missing.toml: gains file not found"),
        (["--sample-rate", "0"], "--sample-rate must be a finite number > 0 Hz"),
        (["--duration", "-1"], "duration must be a finite number > 0"),
        (["--csv", "/no/such/dir/out.csv"], "directory /no/such/dir not found"),
        (["--controller", "lqr"], "Invalid value for '--controller'"),
    ],
)
def test_bad_options_exit_2_with_one_line(args, message) -> None:
    result = invoke("--scenario", "line", *args)
    assert result.exit_code == 2
    assert message in result.output
    if message.startswith("error:"):
        assert len([line for line in result.output.splitlines() if line.strip()]) == 1


def test_missing_scenario_is_a_usage_error() -> None:
    result = invoke()
    assert result.exit_code == 2
    assert "--scenario" in result.output
