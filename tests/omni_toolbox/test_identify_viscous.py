"""``identify --friction viscous``: a hidden robot with viscous rim friction, currents logged.

The oracle is :mod:`tests.omni_toolbox.identify_truth` (an independent NumPy
simulator, not ``play``): the true robot's rim force carries ``-c v``, which the
motion alone cannot tell from the back-EMF. Its currents, with a current sensor's
white noise, see the back-EMF alone: without the extension the current residuals
are correlated with the inputs (misfit), with it they are white and every
parameter, ``c`` included, is recovered within its interval.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from omni_toolbox.cli import cli
from omni_toolbox.identify import design_excitation, identify, write_log
from omni_toolbox.identify.logs import Log
from tests.omni_toolbox import identify_truth
from tests.omni_toolbox.test_identify import GUESS
from tests.omni_toolbox.test_identify_misfit import HIDDEN

Z95 = 1.959963984540054
VISCOUS = 8.0  # N s/m at each rim: 13 % of the back-EMF damping g K_b N / R_w
NOISE = 0.01  # A rms: a Hall current sensor
TRUTH = dataclasses.replace(HIDDEN, viscous=VISCOUS)


@pytest.fixture(scope="module")
def viscous_logs() -> list[Log]:
    """Two 20-s runs at 1 kHz of the hidden robot with viscous friction, currents logged."""
    commands = [design_excitation(GUESS, duration=20, seed=seed).voltage for seed in (41, 42)]
    cases = [
        identify_truth.Case(TRUTH, voltage, seed=50 + index)
        for index, voltage in enumerate(commands)
    ]
    logs = []
    for index, item in enumerate(identify_truth.simulate_many(cases, 1e-3)):
        noise = np.random.default_rng(60 + index).normal(0.0, NOISE, item.current.shape)
        logs.append(
            Log(
                name=f"run{index}.csv",
                t=item.t,
                voltage=item.voltage,
                wheel_angle=item.counts.astype(float) * (2 * math.pi / TRUTH.counts_per_turn),
                counts_per_turn=TRUTH.counts_per_turn,
                current=item.current + noise,
            )
        )
    return logs


def _z(result: object, name: str) -> float:
    low, high = result.ci95()[name]  # type: ignore[attr-defined]
    value = result.parameters()[name]  # type: ignore[attr-defined]
    return float((value - float(getattr(TRUTH, name))) / ((high - low) / (2 * Z95)))


@pytest.mark.slow
def test_viscous_friction_misfit_without_the_extension_consistent_with_it(
    viscous_logs: list[Log],
) -> None:
    without = identify(viscous_logs, robot=GUESS)
    assert without.diagnostics.verdict == "misfit"
    signals = {reason["signal"] for reason in without.diagnostics.reasons}
    assert "current" in signals, without.diagnostics.summary()
    # The motion's damping, read as back-EMF, puts K_b (hence K_t = K_b) many sigmas high.
    assert _z(without, "back_emf_constant") > 4

    result = identify(viscous_logs, robot=GUESS, friction="viscous")
    assert result.diagnostics.verdict == "consistent", result.diagnostics.summary()
    for name in ("mass", "inertia", "torque_constant", "back_emf_constant", "armature_resistance"):
        z = _z(result, name)
        assert abs(z) < 3.5, (name, z)
        assert result.parameters()[name] == pytest.approx(float(getattr(TRUTH, name)), rel=0.03)
    found = result.viscous_friction
    assert found is not None
    low, high = found["ci95"]
    sigma = (high - low) / (2 * Z95)
    assert abs(found["value"] - VISCOUS) < 3.5 * sigma, found
    assert found["value"] == pytest.approx(VISCOUS, rel=0.1)
    # The same figure per rim speed in volts: c / g, g = K_t N / (R_a R_w).
    gain = (
        TRUTH.torque_constant * TRUTH.gear_ratio / (TRUTH.armature_resistance * TRUTH.wheel_radius)
    )
    assert found["voltage_per_rim_speed"] == pytest.approx(VISCOUS / gain, rel=0.1)


def test_viscous_needs_currents(tmp_path: Path) -> None:
    """``--friction viscous`` without currents, or an unknown model: one line, exit 2."""
    excitation = design_excitation(GUESS, duration=4, seed=3)
    run = identify_truth.simulate(TRUTH, excitation.voltage, 1e-3, seed=1)
    log = tmp_path / "log.csv"
    write_log(log, run.t, run.voltage, counts=run.counts)
    guess = tmp_path / "guess.toml"
    GUESS.to_toml(guess)
    for option, fragment in (
        ("viscous", "--friction viscous needs the wheel currents i_1..i_n in every log"),
        ("stribeck", "--friction"),
    ):
        result = CliRunner().invoke(
            cli, ["identify", str(log), "--robot", str(guess), "--friction", option]
        )
        assert result.exit_code == 2, result.output
        assert result.output.startswith("error: ") and result.output.count("\n") == 1
        assert fragment in result.output
    assert sorted(path.name for path in tmp_path.iterdir()) == ["guess.toml", "log.csv"]


@pytest.mark.slow
def test_viscous_in_the_json(viscous_logs: list[Log], tmp_path: Path) -> None:
    paths = []
    for log in viscous_logs:
        path = tmp_path / log.name
        counts = np.rint(log.wheel_angle / (2 * math.pi / TRUTH.counts_per_turn)).astype(np.int64)  # type: ignore[operator]
        write_log(path, log.t, log.voltage, counts=counts, current=log.current)
        paths.append(str(path))
    guess = tmp_path / "guess.toml"
    GUESS.to_toml(guess)
    box = tmp_path / "box.toml"
    robot = tmp_path / "id.toml"
    result = CliRunner().invoke(
        cli,
        [
            "identify", *paths, "--robot", str(guess), "--friction", "viscous", "--json",
            "--uncertainty-out", str(box), "--out", str(robot),
        ],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    # The box carries c |v| at each rim as a load, |v| within the no-load rim speed.
    loads = tomllib.loads(box.read_text())
    no_load = (
        TRUTH.voltage_limit * TRUTH.wheel_radius / (TRUTH.back_emf_constant * TRUTH.gear_ratio)
    )
    per_wheel = VISCOUS * no_load + TRUTH.coulomb
    assert loads["torque"] == pytest.approx(TRUTH.body_radius * 3 * per_wheel, rel=0.03)
    assert "viscous rim friction identified" in robot.read_text()
    assert report["diagnostics"]["verdict"] == "consistent"
    assert report["viscous_friction"]["unit"] == "N s/m"
    assert report["viscous_friction"]["value"] == pytest.approx(VISCOUS, rel=0.1)
    signals = {
        wheel["signal"]
        for entry in report["diagnostics"]["logs"].values()
        for wheel in entry["wheels"]
    }
    assert signals == {"wheel_angle", "current"}


@pytest.mark.slow
def test_held_out_currents_are_tested(viscous_logs: list[Log]) -> None:
    """A held-out log's currents: its residual tests too, with the estimated parameters."""
    result = identify(viscous_logs[:1], robot=GUESS, validate=viscous_logs[1:], friction="viscous")
    held = [test for test in result.diagnostics.tests if test.role == "validation"]
    assert sorted({test.quantity for test in held}) == ["current", "wheel_angle"]
    assert len(held) == 6
    assert result.diagnostics.verdict == "consistent", result.diagnostics.summary()
    for test in held:
        if test.quantity == "current":  # the sensor's white noise is what is left
            assert test.rms == pytest.approx(NOISE, rel=0.1)
    # Without the extension the held-out currents are a misfit too.
    without = identify(viscous_logs[:1], robot=GUESS, validate=viscous_logs[1:])
    assert any(
        reason["role"] == "validation" and reason["signal"] == "current"
        for reason in without.diagnostics.reasons
    )
