"""Identification end to end: excite -> play -> identify on a robot unlike the default.

The oracle is the true robot the logs were played on; the logs carry 500-ppr
quantisation and Coulomb friction, as a real robot's would.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from omni_toolbox.cli import cli
from omni_toolbox.disturbances import WheelFriction
from omni_toolbox.identify import FIXABLE, Log, design_excitation, identify, play
from omni_toolbox.params import RobotParams

# Unlike the default (6 kg, 0.08 kg m^2, K_t 0.026, R_a 7.1, N 14, R_w 0.03, L 0.15, 24 V).
TRUE = RobotParams(
    mass=3.5,
    inertia=0.03,
    body_radius=0.12,
    wheel_radius=0.024,
    torque_constant=0.018,
    armature_resistance=3.2,
    gear_ratio=19.0,
    voltage_limit=12.0,
    encoder_ppr=500,
)
# What the user knows: the geometry exactly, the rest as rough guesses.
GUESS = RobotParams(
    mass=4.0,
    inertia=0.05,
    body_radius=0.12,
    wheel_radius=0.024,
    torque_constant=0.025,
    armature_resistance=4.5,
    gear_ratio=19.0,
    voltage_limit=12.0,
    encoder_ppr=500,
)
COULOMB = 0.3  # N at each rim


def invoke(*args: str) -> str:
    result = CliRunner().invoke(cli, list(args))
    assert result.exit_code == 0, result.output
    return result.output


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Two 20-s estimation runs and one held-out run, played with encoders and friction."""
    root = tmp_path_factory.mktemp("identify")
    (root / "true.toml").write_text("")
    TRUE.to_toml(root / "true.toml")
    GUESS.to_toml(root / "guess.toml")
    paths = {"true": root / "true.toml", "guess": root / "guess.toml"}
    for name, seed, kind in (("a", 1, "multisine"), ("b", 2, "multisine"), ("held", 3, "prbs")):
        profile = root / f"excite_{name}.csv"
        output = invoke(
            "excite", "--robot", str(paths["guess"]), "--duration", "20", "--seed", str(seed),
            "--kind", kind, "--out", str(profile),
        )  # fmt: skip
        assert "predicted travel" in output and "band" in output
        log = root / f"log_{name}.csv"
        invoke(
            "play", str(profile), "--plant-robot", str(paths["true"]), "--sensing", "encoder",
            "--disturbance", f"friction:coulomb={COULOMB}", "--seed", str(seed),
            "--with-pose", "--out", str(log),
        )  # fmt: skip
        paths[name] = log
    paths["root"] = root
    return paths


def _identify_json(logs: dict[str, Path], *extra: str) -> dict:
    output = invoke(
        "identify", str(logs["a"]), str(logs["b"]), "--robot", str(logs["guess"]),
        "--validate", str(logs["held"]), "--json", *extra,
    )  # fmt: skip
    return json.loads(output)


def test_fixed_mass_recovers_every_parameter(logs: dict[str, Path]) -> None:
    root = logs["root"]
    report = _identify_json(
        logs, "--fix", f"mass={TRUE.mass}", "--out", str(root / "id.toml"),
        "--uncertainty-out", str(root / "unc.toml"),
    )  # fmt: skip
    assert set(report) >= {
        "parameters", "ci95", "groups", "coulomb_friction", "fit_percent",
        "validation_fit_percent", "not_identifiable", "assumptions",
    }  # fmt: skip
    for name in ("inertia", "torque_constant", "back_emf_constant", "armature_resistance"):
        truth = float(getattr(TRUE, name))
        assert report["parameters"][name] == pytest.approx(truth, rel=0.02), name
    assert report["parameters"]["mass"] == TRUE.mass
    assert report["not_identifiable"] == []
    assert min(report["fit_percent"].values()) > 95.0
    assert report["validation_fit_percent"]["log_held.csv"] > 95.0
    assert report["pose_fit_percent"]["log_held.csv"] > 95.0
    for wheel in report["coulomb_friction"]:
        assert wheel["force"] == pytest.approx(COULOMB, rel=0.05)
    assert any("back_emf_constant = torque_constant" in note for note in report["assumptions"])
    # The written robot loads everywhere; the box is an uncertainty spec tune accepts.
    robot = RobotParams.from_toml(root / "id.toml")
    assert robot.inertia == pytest.approx(TRUE.inertia, rel=0.02)
    invoke("robot", "--robot", str(root / "id.toml"))
    # At omega_n = 10 rad/s this 12 V robot would saturate on the circle (tune refuses that).
    invoke(
        "tune", "--robot", str(root / "id.toml"), "--uncertainty", str(root / "unc.toml"),
        "--omega-n", "6", "--zeta", "1",
    )  # fmt: skip


def test_uncertainty_box_covers_the_intervals_and_the_friction(logs: dict[str, Path]) -> None:
    import tomllib

    root = logs["root"]
    report = _identify_json(
        logs, "--fix", f"mass={TRUE.mass}", "--uncertainty-out", str(root / "unc2.toml")
    )
    box = tomllib.loads((root / "unc2.toml").read_text())
    for name in ("inertia", "armature_resistance", "torque_constant"):
        value = report["parameters"][name]
        low, high = report["ci95"][name]
        assert value * (1 - box[name]) <= low * (1 + 1e-12)
        assert value * (1 + box[name]) >= high * (1 - 1e-12)
    assert box["mass"] == 0.0 and box["wheel_radius"] == 0.0
    highest = max(wheel["ci95"][1] for wheel in report["coulomb_friction"])
    # Three wheels 120 deg apart: the worst signs give a world force of 2 F, a moment 3 L F.
    assert box["force"] == pytest.approx(2 * highest, rel=0.01)
    assert box["torque"] == pytest.approx(3 * TRUE.body_radius * highest, rel=0.01)


def test_without_a_fixed_value_only_the_groups(logs: dict[str, Path]) -> None:
    written = logs["root"] / "free.toml"
    report = _identify_json(logs, "--out", str(written))
    assert sorted(report["not_identifiable"]) == sorted(
        ["mass", "inertia", "torque_constant", "armature_resistance"]
    )
    assert report["remedy"] and "--fix mass" in report["remedy"]
    assert report["ci95"]["mass"] is None
    g = TRUE.force_gain
    groups = report["groups"]
    assert groups["force_gain_over_mass"]["value"] == pytest.approx(g / TRUE.mass, rel=0.02)
    assert groups["force_gain_arm_over_inertia"]["value"] == pytest.approx(
        g * TRUE.body_radius / TRUE.inertia, rel=0.02
    )
    assert groups["back_emf_per_rim_speed"]["value"] == pytest.approx(
        TRUE.damping_gain / g, rel=0.02
    )
    # K_b alone follows from the groups with the geometry.
    assert report["parameters"]["back_emf_constant"] == pytest.approx(
        TRUE.back_emf_constant, rel=0.02
    )
    assert report["validation_fit_percent"]["log_held.csv"] > 95.0
    # The written robot is the guess moved onto the fitted groups: the same eq. (9).
    robot = RobotParams.from_toml(written)
    assert robot.force_gain / robot.mass == pytest.approx(g / TRUE.mass, rel=0.02)
    assert robot.damping_gain / robot.inertia == pytest.approx(
        TRUE.damping_gain / TRUE.inertia, rel=0.02
    )
    assert robot.mass != pytest.approx(TRUE.mass, rel=0.05)  # the logs could not tell


def _runs_with_currents(robot: RobotParams) -> list[Log]:
    runs = []
    for seed in (5, 6):
        excitation = design_excitation(GUESS, duration=10, seed=seed)
        log, _ = play(
            excitation.t, excitation.voltage, robot=robot, sensing="encoder", seed=seed,
            disturbances=[WheelFriction(coulomb=COULOMB)], with_currents=True,
            name=f"run{seed}",
        )  # fmt: skip
        runs.append(log)
    return runs


def test_currents_separate_the_motor_constants() -> None:
    result = identify(_runs_with_currents(TRUE), robot=GUESS)
    assert result.not_identifiable == ()
    assert result.physical.assumed_equal_constants  # K_b = K_t closes the set
    for name in FIXABLE:
        assert result.parameters()[name] == pytest.approx(float(getattr(TRUE, name)), rel=0.02)


def test_currents_and_a_mass_tell_k_b_from_k_t() -> None:
    unlike = dataclasses.replace(TRUE, back_emf_constant=1.15 * TRUE.torque_constant)
    result = identify(_runs_with_currents(unlike), robot=GUESS, fix={"mass": TRUE.mass})
    assert not result.physical.assumed_equal_constants
    for name in FIXABLE:
        assert result.parameters()[name] == pytest.approx(float(getattr(unlike, name)), rel=0.02)


def test_unknown_initial_velocity_and_saturated_samples() -> None:
    excitation = design_excitation(GUESS, duration=12, seed=9)
    # Commanded beyond the limit: the drive clips, the log holds the applied voltage.
    commanded = 3.0 * excitation.voltage
    log, _ = play(
        excitation.t, commanded, robot=TRUE, sensing="encoder", seed=9,
        disturbances=[WheelFriction(coulomb=COULOMB)],
    )  # fmt: skip
    saturated = np.abs(commanded) >= TRUE.voltage_limit
    assert saturated.mean() > 0.02

    raw = Log("raw", log.t, log.voltage, log.wheel_angle, log.counts_per_turn)
    assert np.max(np.abs(log.voltage)) == TRUE.voltage_limit
    # Cut the first 3 s: the run now starts in motion, with counts far from zero.
    moving = raw.sliced(3000)
    result = identify([moving], robot=GUESS, fix={"mass": TRUE.mass})
    speed = np.linalg.norm(result.fit.initial_velocity[0][:2])
    assert speed > 0.01  # it did start in motion, and the fit found it
    for name in ("inertia", "torque_constant", "armature_resistance"):
        assert result.parameters()[name] == pytest.approx(float(getattr(TRUE, name)), rel=0.02)
    assert any("voltage limit" in note for note in result.assumptions)


def test_fix_errors_exit_2(logs: dict[str, Path]) -> None:
    for token, message in (
        ("weight=3", "--fix weight: unknown parameter"),
        ("mass=-1", "--fix mass=-1.0: expected a finite number > 0"),
        ("mass", "--fix 'mass': expected NAME=VALUE"),
    ):
        result = CliRunner().invoke(
            cli, ["identify", str(logs["a"]), "--robot", str(logs["guess"]), "--fix", token]
        )
        assert result.exit_code == 2
        assert message in result.output


def test_plot_is_written(logs: dict[str, Path]) -> None:
    path = logs["root"] / "fit.png"
    output = invoke(
        "identify", str(logs["a"]), "--robot", str(logs["guess"]), "--fix",
        f"mass={TRUE.mass}", "--validate", str(logs["held"]), "--plot", str(path),
    )  # fmt: skip
    assert path.stat().st_size > 10_000
    assert "fit % (wheel angles), validation: log_held.csv" in output
    assert math.isfinite(float(output.split("log_held.csv ")[1].split()[0]))
