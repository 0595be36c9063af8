"""RobotParams: validation, the default robot, TOML round trips, batches."""

from __future__ import annotations

import dataclasses
import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given

from omni_toolbox.exceptions import (
    InputFileError,
    LayoutWarning,
    ParameterError,
    ParameterTypeError,
)
from omni_toolbox.params import PAPER_WHEEL_ANGLES, RobotParams, stack_params
from tests.conftest import robots

REPO = Path(__file__).resolve().parents[2]
GOOD = {
    "mass": 6.0,
    "inertia": 0.08,
    "body_radius": 0.15,
    "wheel_radius": 0.03,
    "torque_constant": 0.026,
    "armature_resistance": 7.1,
}


def test_default_robot_values() -> None:
    robot = RobotParams.default()
    assert (robot.mass, robot.inertia, robot.body_radius, robot.wheel_radius) == (
        6.0,
        0.08,
        0.15,
        0.03,
    )
    assert (robot.torque_constant, robot.gear_ratio, robot.armature_resistance) == (
        0.026,
        14.0,
        7.1,
    )
    assert (robot.voltage_limit, robot.encoder_ppr) == (24.0, 500)
    assert robot.back_emf_constant == robot.torque_constant
    assert robot.wheel_angles == pytest.approx((0.0, 2 * math.pi / 3, 4 * math.pi / 3))
    assert robot.counts_per_wheel_turn == 2000


def test_example_file_is_the_default_robot() -> None:
    assert RobotParams.from_toml(REPO / "examples" / "default_robot.toml") == RobotParams.default()


def test_defaults_of_optional_fields() -> None:
    robot = RobotParams(**GOOD)
    assert robot.gear_ratio == 1.0
    assert robot.back_emf_constant == 0.026
    assert robot.wheel_angles == PAPER_WHEEL_ANGLES
    assert robot.voltage_limit == 24.0
    assert robot.encoder_ppr == 500


def test_explicit_back_emf_constant_is_kept() -> None:
    assert RobotParams(**GOOD, back_emf_constant=0.03).back_emf_constant == 0.03


def test_frozen() -> None:
    robot = RobotParams.default()
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot.mass = 1.0  # type: ignore[misc]


def test_derived_gains_closed_form() -> None:
    robot = RobotParams.default()
    assert robot.force_gain == pytest.approx(14 * 0.026 / (0.03 * 7.1), rel=1e-15)
    assert robot.damping_gain == pytest.approx(14**2 * 0.026**2 / (7.1 * 0.03**2), rel=1e-15)


POSITIVE_FIELDS = [
    "mass",
    "inertia",
    "body_radius",
    "wheel_radius",
    "torque_constant",
    "armature_resistance",
    "gear_ratio",
    "back_emf_constant",
    "voltage_limit",
]


@pytest.mark.parametrize("field", POSITIVE_FIELDS)
@pytest.mark.parametrize("value", [0.0, -1.5, math.nan, math.inf, -math.inf])
def test_non_positive_or_non_finite_values_are_rejected(field: str, value: float) -> None:
    with pytest.raises(ParameterError) as info:
        RobotParams(**{**GOOD, field: value})
    message = str(info.value)
    assert message.startswith(f"{field} must be a finite number > 0")
    assert repr(value) in message
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        (field, value)
        for field in POSITIVE_FIELDS
        for value in ("6", True, None, [1.0])
        # None is the documented "equal to torque_constant" for back_emf_constant.
        if not (field == "back_emf_constant" and value is None)
    ],
)
def test_wrong_types_are_rejected(field: str, value: object) -> None:
    with pytest.raises(ParameterTypeError) as info:
        RobotParams(**{**GOOD, field: value})
    assert str(info.value).startswith(f"{field} must be a real number")
    assert repr(value) in str(info.value)
    assert isinstance(info.value, TypeError)


@pytest.mark.parametrize("value", [0, -3])
def test_encoder_ppr_must_be_positive(value: int) -> None:
    with pytest.raises(
        ParameterError, match=rf"encoder_ppr must be a whole number > 0, got {value}"
    ):
        RobotParams(**GOOD, encoder_ppr=value)


@pytest.mark.parametrize("value", [500.0, "500", True])
def test_encoder_ppr_must_be_an_integer(value: object) -> None:
    with pytest.raises(ParameterTypeError, match="encoder_ppr must be a whole number"):
        RobotParams(**GOOD, encoder_ppr=value)  # type: ignore[arg-type]


def test_fewer_than_three_wheels() -> None:
    with pytest.raises(ParameterError, match=r"wheel_angles must hold at least 3 wheels, got 2"):
        RobotParams(**GOOD, wheel_angles=(0.0, math.pi))


@pytest.mark.parametrize(
    "angles",
    [(0.0, 0.0, 0.0), (0.0, math.pi, 0.0), (0.0, math.pi, 2 * math.pi, 3 * math.pi)],
)
def test_rank_deficient_layouts(angles: tuple[float, ...]) -> None:
    with pytest.raises(ParameterError, match=r"rank-deficient B_k \(eq\. \(3\)\)"):
        RobotParams(**GOOD, wheel_angles=angles)


def test_non_finite_and_non_numeric_wheel_angles() -> None:
    with pytest.raises(ParameterError, match=r"wheel_angles\[1\] must be a finite angle"):
        RobotParams(**GOOD, wheel_angles=(0.0, math.nan, 1.0))
    with pytest.raises(ParameterTypeError, match=r"wheel_angles\[2\] must be a real number"):
        RobotParams(**GOOD, wheel_angles=(0.0, 1.0, "2"))  # type: ignore[arg-type]
    with pytest.raises(ParameterTypeError, match=r"wheel_angles must be a sequence"):
        RobotParams(**GOOD, wheel_angles=1.0)  # type: ignore[arg-type]


def test_four_wheels_are_accepted() -> None:
    angles = tuple(math.pi / 4 + k * math.pi / 2 for k in range(4))
    assert RobotParams(**GOOD, wheel_angles=angles).n_wheels == 4


@given(robots())
def test_toml_round_trip(tmp_path_factory: pytest.TempPathFactory, robot: RobotParams) -> None:
    path = tmp_path_factory.mktemp("robots") / "robot.toml"
    robot.to_toml(path)
    assert RobotParams.from_toml(path) == robot


def test_unknown_key_is_named(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text("mass = 6.0\nmas = 1.0\n")
    with pytest.raises(InputFileError, match=r"robot\.toml: unknown key 'mas'"):
        RobotParams.from_toml(path)


def test_missing_required_key_is_named(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text("mass = 6.0\n")
    with pytest.raises(InputFileError, match=r"missing required key 'inertia'"):
        RobotParams.from_toml(path)


def test_bad_value_in_file_names_file_and_field(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    text = "\n".join(f"{k} = {v}" for k, v in GOOD.items()).replace("mass = 6.0", "mass = -6.0")
    path.write_text(text)
    with pytest.raises(ParameterError, match=r"robot\.toml: mass must be a finite number > 0 kg"):
        RobotParams.from_toml(path)


def test_invalid_toml_and_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text("mass = = 6\n")
    with pytest.raises(InputFileError, match="not valid TOML"):
        RobotParams.from_toml(path)
    with pytest.raises(InputFileError, match="robot file not found"):
        RobotParams.from_toml(tmp_path / "absent.toml")


def test_stack_params_matches_fields() -> None:
    first = RobotParams.default()
    second = dataclasses.replace(first, mass=9.0, gear_ratio=20.0)
    batch = stack_params([first, second])
    np.testing.assert_array_equal(batch.mass, [6.0, 9.0])
    np.testing.assert_array_equal(batch.force_gain, [first.force_gain, second.force_gain])
    np.testing.assert_array_equal(batch.damping_gain, [first.damping_gain, second.damping_gain])
    assert batch.wheel_angles.shape == (2, 3)
    assert batch.n_wheels == 3


def test_stack_params_rejects_mixed_wheel_counts() -> None:
    four = RobotParams(**GOOD, wheel_angles=(0.0, 1.5, 3.0, 4.5))
    with pytest.raises(ParameterError, match="one wheel count"):
        stack_params([RobotParams.default(), four])
    with pytest.raises(ParameterError, match="at least one robot"):
        stack_params([])


def test_directory_and_non_utf8_files(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="robot file is a directory, expected a TOML file"):
        RobotParams.from_toml(tmp_path)
    path = tmp_path / "robot.toml"
    path.write_bytes(b"mass = 6.0\xff\n")
    with pytest.raises(InputFileError, match="not valid TOML"):
        RobotParams.from_toml(path)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"gear_ratio": 1e200}, r"gear_ratio = 1e\+200 puts the eq\. \(9\) quantity damping_gain"),
        ({"mass": 5e-324}, r"mass = 5e-324 puts the eq\. \(9\) quantity b_1"),
        ({"wheel_radius": 1e-160}, r"wheel_radius = 1e-160 puts the eq\. \(9\) quantity"),
        ({"inertia": 1e-310}, r"inertia = 1e-310 puts the eq\. \(9\) quantity"),
        ({"torque_constant": 1e-300, "gear_ratio": 1e-10}, r"torque_constant = 1e-300 puts"),
        ({"mass": 10**400}, r"mass must be a finite number > 0 kg, got an integer of 401 digits"),
        ({"wheel_angles": (0.0, 1e300, 2e300)}, r"wheel_angles\[1\] must be a finite angle"),
        ({"wheel_angles": (0.0, 10**400, 1.0)}, r"wheel_angles\[1\] must be a finite angle"),
    ],
)
def test_out_of_range_values_are_refused_naming_the_field(
    changes: dict[str, object], message: str
) -> None:
    with pytest.raises(ParameterError, match=message):
        RobotParams(**{**GOOD, **changes})  # type: ignore[arg-type]


def test_a_400_digit_toml_integer_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    lines = [f"{k} = {v!r}" for k, v in GOOD.items() if k != "mass"]
    path.write_text("\n".join([f"mass = 1{'0' * 400}", *lines]) + "\n")
    with pytest.raises(ParameterError, match=r"robot\.toml: mass must be a finite number > 0 kg"):
        RobotParams.from_toml(path)


@pytest.mark.parametrize(
    ("degrees", "condition"), [((0.0, 0.1, 0.2), "9.5e+06"), ((0.0, 0.01, 0.02), "9.5e+08")]
)
def test_a_nearly_singular_layout_is_refused_with_its_condition_number(
    degrees: tuple[float, ...], condition: str
) -> None:
    angles = tuple(math.radians(d) for d in degrees)
    with pytest.raises(ParameterError, match=rf"condition number {re.escape(condition)} above"):
        RobotParams(**{**GOOD, "wheel_angles": angles})  # type: ignore[arg-type]


def test_an_ill_conditioned_layout_warns_with_its_condition_number() -> None:
    angles = tuple(math.radians(d) for d in (0.0, 1.0, 2.0))
    with pytest.warns(LayoutWarning, match=r"condition number 9\.5e\+04 above 1e\+03"):
        robot = RobotParams(**{**GOOD, "wheel_angles": angles})  # type: ignore[arg-type]
    assert robot.wheel_angles == angles
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        RobotParams(**GOOD)  # the paper's layout: condition number 4.7, no warning
        RobotParams(**{**GOOD, "wheel_angles": tuple(math.radians(d) for d in (0, 10, 20))})


def test_numpy_scalars_are_accepted_like_python_numbers() -> None:
    robot = RobotParams(
        mass=np.float32(6.0),
        inertia=np.float64(0.08),
        body_radius=0.15,
        wheel_radius=0.03,
        torque_constant=0.026,
        armature_resistance=np.int64(7),
        gear_ratio=np.int32(14),
        wheel_angles=np.array(PAPER_WHEEL_ANGLES),
        encoder_ppr=np.int64(500),
    )
    assert (robot.mass, robot.armature_resistance, robot.gear_ratio) == (6.0, 7.0, 14.0)
    assert all(type(v) is float for v in (robot.mass, robot.inertia, robot.gear_ratio))
    assert robot.wheel_angles == PAPER_WHEEL_ANGLES and robot.encoder_ppr == 500
