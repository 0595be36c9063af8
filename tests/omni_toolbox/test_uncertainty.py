"""The uncertainty spec (core): TOML, defaults, validation, corners, the one perturbation."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import design.uncertainty
from omni_toolbox.exceptions import InputFileError, ParameterError
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import WEAKEST_SIGNS, UncertaintySpec

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "uncertainty.toml"


def test_example_file_is_the_default() -> None:
    assert UncertaintySpec.from_toml(EXAMPLE) == UncertaintySpec.default()


def test_missing_keys_take_the_default(tmp_path: Path) -> None:
    path = tmp_path / "u.toml"
    path.write_text("mass = 0.05\nforce = 0\n")
    spec = UncertaintySpec.from_toml(path)
    assert spec.mass == 0.05 and spec.force == 0.0
    assert spec.inertia == UncertaintySpec.default().inertia


@pytest.mark.parametrize(
    ("text", "error", "message"),
    [
        ("masss = 0.1\n", InputFileError, "unknown key 'masss'"),
        ("mass = 1.5\n", ParameterError, "uncertainty mass must be a relative error in [0, 1)"),
        ("force = -1\n", ParameterError, "uncertainty force must be a finite bound >= 0 N"),
        ("mass = [\n", InputFileError, "not valid TOML"),
    ],
)
def test_bad_files_name_what_is_wrong(
    tmp_path: Path, text: str, error: type[Exception], message: str
) -> None:
    path = tmp_path / "u.toml"
    path.write_text(text)
    with pytest.raises(error) as info:
        UncertaintySpec.from_toml(path)
    assert message in str(info.value)
    assert str(path) in str(info.value)


def test_corners_scale_the_back_emf_with_the_torque_constant() -> None:
    robot = RobotParams.default()
    spec = UncertaintySpec(
        mass=0.1, inertia=0, torque_constant=0.2, armature_resistance=0, wheel_radius=0
    )
    corners = spec.corners(robot)
    assert len(corners) == 4
    assert sorted(c.mass for c in corners) == pytest.approx([5.4, 5.4, 6.6, 6.6])
    for corner in corners:
        assert corner.back_emf_constant == pytest.approx(corner.torque_constant)


def test_design_re_exports_the_core_spec() -> None:
    assert design.uncertainty.UncertaintySpec is UncertaintySpec


def test_perturb_keeps_the_ratio_of_back_emf_to_torque_constant() -> None:
    # A robot whose K_b differs from K_t: -10 % on the motor constant scales both by 0.9.
    # Setting K_b = K_t (1 - err) instead would give 0.0234 V s/rad, not 0.027.
    robot = dataclasses.replace(RobotParams.default(), back_emf_constant=0.03)
    spec = UncertaintySpec(torque_constant=0.1)
    weak = spec.perturb(robot, {"torque_constant": -1.0})
    assert weak.torque_constant == pytest.approx(0.026 * 0.9)
    assert weak.back_emf_constant == pytest.approx(0.027)
    assert weak.damping_gain == pytest.approx(robot.damping_gain * 0.81)
    strong = spec.perturb(robot, {"torque_constant": 0.5})
    assert strong.back_emf_constant == pytest.approx(0.03 * 1.05)


def test_weakest_corner_has_the_least_acceleration_per_volt() -> None:
    robot = dataclasses.replace(RobotParams.default(), back_emf_constant=0.03)
    spec = UncertaintySpec.default()
    weak = spec.weakest_corner(robot)
    assert weak.mass == pytest.approx(6.0 * 1.2)
    assert weak.inertia == pytest.approx(0.08 * 1.2)
    assert weak.torque_constant == pytest.approx(0.026 * 0.9)
    assert weak.back_emf_constant == pytest.approx(0.027)
    assert weak.armature_resistance == pytest.approx(7.1 * 1.2)
    assert weak.wheel_radius == pytest.approx(0.03 * 1.05)

    def per_volt(r: RobotParams) -> tuple[float, float]:
        return r.force_gain / r.mass, r.force_gain / r.inertia

    corners = spec.corners(robot)
    assert min(per_volt(c)[0] for c in corners) == pytest.approx(per_volt(weak)[0])
    assert min(per_volt(c)[1] for c in corners) == pytest.approx(per_volt(weak)[1])
    assert set(WEAKEST_SIGNS) == {
        "mass",
        "inertia",
        "torque_constant",
        "armature_resistance",
        "wheel_radius",
    }


@pytest.mark.parametrize(
    ("fractions", "message"),
    [({"gear_ratio": 1.0}, "unknown parameter 'gear_ratio'"), ({"mass": 1.5}, "in [-1, 1]")],
)
def test_perturb_refuses_unknown_names_and_fractions(
    fractions: dict[str, float], message: str
) -> None:
    with pytest.raises(ParameterError, match=message.replace("[", r"\[").replace("]", r"\]")):
        UncertaintySpec.default().perturb(RobotParams.default(), fractions)
