"""The Gains record: documented defaults, validation, TOML round trip, equivalent PID."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from omni_toolbox.exceptions import InputFileError, ParameterError, ParameterTypeError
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


def _axis(**changes: float) -> AxisGains:
    values = {"kp": 100.0, "kd": 20.0, "rho": 2.0, "phi": 0.02, "kp_pid": 300.0}
    values.update(ki_pid=1000.0, kd_pid=30.0)
    values.update(changes)
    return AxisGains(**values)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"kp": 1e300}, r"\[x\] kp, kd: the PD closed loop has a pole at 1e\+150 rad/s, above"),
        ({"kd": 1e5}, r"\[x\] kp, kd: the PD closed loop"),
        ({"ki_pid": 1e15}, r"\[x\] kp_pid, ki_pid, kd_pid: the PID closed loop"),
        ({"rho": 50.0}, r"\[x\] rho, phi: T_s rho / Phi = 2.5 must be < 2"),
        ({"kp": math.inf}, "kp must be a finite number > 0"),
        ({"rho": -1.0}, "rho must be a finite number >= 0"),
    ],
)
def test_insane_gains_are_refused_naming_the_key(change: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(ParameterError, match=message):
        data = Gains(sample_time=1e-3, axes=(_axis(**change), _axis(), _axis())).to_dict()
        Gains.from_dict(data, source="g.toml")


def test_gains_re_timed_in_code_are_not_refused_for_their_new_rate() -> None:
    """A simulation at another rate re-times the gains (and warns); only files are checked."""
    import dataclasses

    slow = dataclasses.replace(Gains.default(), sample_time=0.025)  # T_s rho / Phi = 2.5
    assert slow.sample_time == 0.025
    with pytest.raises(ParameterError, match=r"g\.toml: \[x\] rho, phi: T_s rho / Phi = 2.5"):
        Gains.from_dict(slow.to_dict(), source="g.toml")


def test_rho_zero_is_refused_where_the_recorded_box_perturbs_the_axis() -> None:
    from omni_toolbox.uncertainty import UncertaintySpec

    axes = (_axis(rho=0.0, phi=0.0), _axis(), _axis())
    Gains(sample_time=1e-3, axes=axes)  # type: ignore[arg-type]  # nothing recorded: a PD
    with pytest.raises(ParameterError, match=r"\[x\] rho must be > 0: the \[uncertainty\]"):
        Gains(sample_time=1e-3, axes=axes, uncertainty=UncertaintySpec.default().to_dict())  # type: ignore[arg-type]
    exact = UncertaintySpec(
        mass=0, inertia=0, torque_constant=0, armature_resistance=0, wheel_radius=0, force=0,
        torque=0.1,
    )  # fmt: skip
    Gains(sample_time=1e-3, axes=axes, uncertainty=exact.to_dict())  # type: ignore[arg-type]


def test_rho_is_checked_against_the_recorded_delta() -> None:
    axes = (_axis(), _axis(), _axis())
    Gains(sample_time=1e-3, axes=axes, spec={"delta": [1.5, 2.0, 0.5]})  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"\[y\] rho 2 m/s\^2 is below the delta 2.5 m/s\^2"):
        Gains(sample_time=1e-3, axes=axes, spec={"delta": [1.5, 2.5, 0.5]})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("table", "text", "error", "message"),
    [
        (
            "uncertainty",
            "mass = 2.0",
            ParameterError,
            r"g\.toml: \[uncertainty\]: uncertainty mass",
        ),
        ("uncertainty", "masss = 0.1", InputFileError, r"g\.toml: \[uncertainty\]: unknown key"),
        ("robot", "mass = -1.0", ParameterError, r"g\.toml: \[robot\]: mass must be"),
        ("spec", "delta = [{a = 1}]", InputFileError, r"g\.toml: \[spec\] delta: must be"),
    ],
)
def test_embedded_tables_are_validated(
    tmp_path: Path, table: str, text: str, error: type[Exception], message: str
) -> None:
    gains = Gains.default(robot=RobotParams.default())
    data = gains.to_dict()
    data["uncertainty"] = {"mass": 0.1}
    key, value = text.split(" = ", 1)
    import tomllib

    data[table] = {**data.get(table, {}), key: tomllib.loads(f"v = {value}")["v"]}
    with pytest.raises(error) as info:
        Gains.from_dict(data, source="g.toml")
    assert "\n" not in str(info.value)
    assert info.match(message)
    assert str(info.value).count("g.toml") == 1


def test_certified_must_be_a_boolean(tmp_path: Path) -> None:
    data = Gains.default().to_dict()
    data["certified"] = "yes"
    with pytest.raises(ParameterTypeError, match="certified must be true or false"):
        Gains.from_dict(data, source="g.toml")
