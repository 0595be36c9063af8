"""The Gains record: documented defaults, validation, TOML round trip, equivalent PID."""

from __future__ import annotations

from pathlib import Path

import pytest

from omni_toolbox.exceptions import InputFileError, ParameterError
from omni_toolbox.gains import AxisGains, Gains
from omni_toolbox.params import RobotParams


def test_default_pid_has_the_documented_triple_pole() -> None:
    gains = Gains.default()
    for axis in gains.axes:
        # p^3 + K_d p^2 + K_p p + K_i = (p + 10)^3
        assert (axis.kd_pid, axis.kp_pid, axis.ki_pid) == (30.0, 300.0, 1000.0)
        assert gains.sample_time * axis.rho / axis.phi == pytest.approx(0.1)


def test_equivalent_pid_is_the_boundary_layer_closed_form() -> None:
    axis = AxisGains(kp=100, kd=20, rho=2, phi=0.02, kp_pid=1, ki_pid=1, kd_pid=1)
    # ratio rho/Phi = 100: (K_p + 100 K_d, 100 K_p, K_d + 100)
    assert axis.equivalent_pid == pytest.approx((2100.0, 10000.0, 120.0))


def test_round_trip_with_provenance(tmp_path: Path) -> None:
    gains = Gains.default(robot=RobotParams.default())
    path = tmp_path / "g.toml"
    gains.to_toml(path)
    assert Gains.from_toml(path) == gains


@pytest.mark.parametrize(
    ("change", "error", "message"),
    [
        ({"kp": -1.0}, ParameterError, "kp must be a finite number > 0"),
        ({"bogus": 1.0}, InputFileError, "bogus"),
    ],
)
def test_bad_axis_tables_name_the_key(
    tmp_path: Path,
    change: dict,
    error: type[Exception],
    message: str,  # type: ignore[type-arg]
) -> None:
    data = Gains.default().to_dict()
    data["x"] = {**data["x"], **change}
    with pytest.raises(error) as info:
        Gains.from_dict(data, source="g.toml")
    assert message in str(info.value) and "[x]" in str(info.value)


def test_gains_file_errors_name_the_file_table_and_key(tmp_path: Path) -> None:
    good = Gains.default()
    path = tmp_path / "gains.toml"
    good.to_toml(path)
    text = path.read_text()
    path.write_text(text.replace("kp = 100.0", "kq = 100.0", 1))
    with pytest.raises(InputFileError, match=r"unknown key 'kq' in \[x\]; expected kp, kd"):
        Gains.from_toml(path)
    path.write_text(text.replace("kp = 100.0\n", "", 1))
    with pytest.raises(InputFileError, match=r"missing key 'kp' in \[x\]"):
        Gains.from_toml(path)
    path.write_text(text.replace("sample_time = 0.001", "sample_time = -0.001"))
    with pytest.raises(
        ParameterError, match=r"gains\.toml: sample_time must be a finite number > 0 s"
    ):
        Gains.from_toml(path)
