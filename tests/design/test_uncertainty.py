"""The uncertainty spec: TOML, defaults, validation, corners."""

from __future__ import annotations

from pathlib import Path

import pytest

from design.uncertainty import UncertaintySpec
from omni_toolbox.exceptions import InputFileError, ParameterError
from omni_toolbox.params import RobotParams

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
