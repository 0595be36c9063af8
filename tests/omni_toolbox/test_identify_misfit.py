"""identify when the robot is not its model: residual diagnostics, the verdict, what is written.

Two oracles:

* ``play`` (eq. (9) itself, compiled) with 500-ppr encoders at a random phase and
  Coulomb friction: exact structure, where no misfit may be reported; its logs
  decimated from 1 kHz to 200 Hz are the fast misfit case (the model then steps
  a 5-ms ZOH the robot never saw);
* :mod:`tests.omni_toolbox.identify_truth`, an independent NumPy simulator of a
  robot that is not the model (inductance, input delay, viscous friction, unequal
  motors, decimation), for the mismatch cases of issue 23 (slow: a Python RK4).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from omni_toolbox.cli import cli
from omni_toolbox.disturbances import WheelFriction
from omni_toolbox.identify import (
    design_excitation,
    identify,
    play,
    plot_fit,
    uncertainty_box,
    write_log,
)
from omni_toolbox.identify.diagnostics import ALPHA, LAGS, diagnose
from omni_toolbox.identify.logs import Log
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec
from tests.omni_toolbox import identify_truth
from tests.omni_toolbox.test_identify import COULOMB, GUESS, TRUE

Z95 = 1.959963984540054


def run(*args: str) -> Any:
    return CliRunner().invoke(cli, list(args))


@pytest.fixture(scope="module")
def played(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Two 20-s runs at 1 kHz on the exact structure, and the same runs decimated to 200 Hz."""
    root = tmp_path_factory.mktemp("misfit")
    GUESS.to_toml(root / "guess.toml")
    paths = {"root": root, "guess": root / "guess.toml"}
    for name, seed in (("a", 11), ("b", 12)):
        excitation = design_excitation(GUESS, duration=20, seed=seed)
        log, counts = play(
            excitation.t, excitation.voltage, robot=TRUE, sensing="encoder", seed=seed,
            disturbances=[WheelFriction(coulomb=COULOMB)], name=name,
        )  # fmt: skip
        assert counts is not None
        paths[name] = root / f"{name}.csv"
        write_log(paths[name], log.t, log.voltage, counts=counts)
        paths[f"{name}200"] = root / f"{name}200.csv"
        write_log(paths[f"{name}200"], log.t[::5], log.voltage[::5], counts=counts[::5])
    return paths


def test_exact_structure_is_consistent(played: dict[str, Path]) -> None:
    root = played["root"]
    result = run(
        "identify", str(played["a"]), str(played["b"]), "--robot", str(played["guess"]),
        "--fix", f"mass={TRUE.mass}", "--json", "--out", str(root / "id.toml"),
        "--uncertainty-out", str(root / "box.toml"),
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    diagnostics = report["diagnostics"]
    assert diagnostics["verdict"] == "consistent", diagnostics["reasons"]
    assert diagnostics["reasons"] == []
    assert "of the true values" in report["ci95_meaning"]
    assert set(diagnostics["logs"]) == {"a.csv", "b.csv"}
    for entry in diagnostics["logs"].values():
        assert entry["role"] == "estimation" and entry["fit_percent"] > 99.0
        assert len(entry["wheels"]) == 3
        for wheel in entry["wheels"]:
            assert len(wheel["autocorrelation"]) == LAGS
            assert wheel["autocorrelation_band99"] == pytest.approx(2.5758 / math.sqrt(20000), 1e-4)
            assert wheel["ljung_box"]["p_value"] >= diagnostics["per_test_threshold"]
            # Quantisation noise only: the residual is a count's uniform error, q / sqrt 12.
            quantum = 2 * math.pi / TRUE.counts_per_wheel_turn
            assert wheel["rms_rad"] == pytest.approx(quantum / math.sqrt(12), rel=0.1)
            assert len(wheel["cross_correlation"]) == 3
    for name in ("inertia", "torque_constant", "armature_resistance"):  # one seed: |z| < 3.5
        low, high = report["ci95"][name]
        z = (report["parameters"][name] - float(getattr(TRUE, name))) / ((high - low) / (2 * Z95))
        assert abs(z) < 3.5, (name, z)
    text = (root / "id.toml").read_text()
    assert "# residual diagnostics: consistent" in text
    assert RobotParams.from_toml(root / "id.toml").inertia == pytest.approx(TRUE.inertia, 1e-3)
    assert "# residual diagnostics: consistent" in (root / "box.toml").read_text()


def test_decimated_logs_are_a_misfit(played: dict[str, Path]) -> None:
    """200-Hz logs of a 1-kHz command: inertia many sigmas off, and the verdict says so."""
    root = played["root"]
    logs = [str(played["a200"]), str(played["b200"])]
    common = ["--robot", str(played["guess"]), "--fix", f"mass={TRUE.mass}"]
    result = run("identify", *logs, *common, "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    diagnostics = report["diagnostics"]
    assert diagnostics["verdict"] == "misfit"
    assert "NOT 95 % intervals" in report["ci95_meaning"]
    reasons = diagnostics["reasons"]
    assert {reason["log"] for reason in reasons} == {"a200.csv", "b200.csv"}
    whiteness = [reason for reason in reasons if reason["test"] == "whiteness"]
    assert len(whiteness) == 6  # every wheel of both logs
    for reason in whiteness:
        assert reason["lag"] == 1 and reason["value"] > 0.5 > reason["band99"]
        assert reason["p_value"] < diagnostics["per_test_threshold"]
    for reason in reasons:  # a band is never below the white residual's 2.576 / sqrt(N)
        assert reason["band99"] >= 2.5758 / math.sqrt(4001) * (1 - 1e-6), reason
    # What the verdict warns of: the model's interval misses the truth by many sigmas.
    low, high = report["ci95"]["inertia"]
    z = (report["parameters"]["inertia"] - TRUE.inertia) / ((high - low) / (2 * Z95))
    assert abs(z) > 10, z
    # The text says it, and the intervals are labelled as the model's.
    result = run("identify", *logs, *common, "--out", str(root / "mis.toml"))
    assert result.exit_code == 0, result.output
    assert "residual diagnostics: MISFIT" in result.output
    assert "NOT 95 % intervals of the true values" in result.output
    assert "model 95 % [" in result.output and "  95 % [" not in result.output
    text = (root / "mis.toml").read_text()
    assert "# residual diagnostics: misfit" in text and "a200.csv wheel" in text
    RobotParams.from_toml(root / "mis.toml")  # the verdict is a comment: it still loads
    # No box from a misfit, and nothing else written either.
    result = run(
        "identify", *logs, *common, "--out", str(root / "none.toml"),
        "--uncertainty-out", str(root / "none_box.toml"),
    )  # fmt: skip
    assert result.exit_code == 2
    assert result.output.count("\n") == 1 and "Traceback" not in result.output
    assert result.output.startswith("error: --uncertainty-out: no box written")
    assert "misfit" in result.output and "lag 1" in result.output
    assert not (root / "none.toml").exists() and not (root / "none_box.toml").exists()


def test_diagnostics_oracle_white_and_coloured() -> None:
    """The tests themselves: white noise passes, an AR(1) residual and an input echo fail."""
    rng = np.random.default_rng(5)
    count = 5000
    u = rng.standard_normal((count, 3)).cumsum(axis=0) * 0.01  # a coloured input
    white = rng.standard_normal((count, 3))
    consistent = diagnose([("w", "estimation", white, u)], {"w": 99.0}, {})
    assert consistent.verdict == "consistent"
    ar = np.zeros((count, 3))
    for k in range(1, count):
        ar[k] = 0.3 * ar[k - 1] + white[k]
    coloured = diagnose([("ar", "estimation", ar, u)], {}, {})
    assert coloured.verdict == "misfit"
    first = coloured.reasons[0]
    assert first["test"] == "whiteness" and first["lag"] == 1
    assert first["value"] == pytest.approx(0.3, abs=0.05)
    u_white = rng.standard_normal((count, 3))
    echo = white.copy()
    echo[3:, 1] += 0.2 * u_white[:-3, 2]  # wheel 2's residual echoes u_3, 3 samples late
    found = diagnose([("echo", "validation", echo, u_white)], {}, {})
    cross = [r for r in found.reasons if r["test"] == "input-residual"]
    assert cross and cross[0]["wheel"] == 2 and cross[0]["input"] == "u_3"
    assert cross[0]["lag"] == 3 and cross[0]["role"] == "validation"
    assert found.threshold == pytest.approx(ALPHA / 12)


# --- the independent simulator of a robot that is not the model (slow) ---------------------

HIDDEN = identify_truth.Truth(
    mass=TRUE.mass, inertia=TRUE.inertia, body_radius=TRUE.body_radius,
    wheel_radius=TRUE.wheel_radius, torque_constant=TRUE.torque_constant,
    back_emf_constant=TRUE.torque_constant, armature_resistance=TRUE.armature_resistance,
    gear_ratio=TRUE.gear_ratio, voltage_limit=TRUE.voltage_limit,
    counts_per_turn=TRUE.counts_per_wheel_turn, coulomb=COULOMB,
)  # fmt: skip
CASES: dict[str, tuple[identify_truth.Truth, int, int]] = {
    # name: (the hidden robot, input delay in samples, decimation)
    "exact": (HIDDEN, 0, 1),
    "decimated 200 Hz": (HIDDEN, 0, 5),
    "viscous + 1-sample delay": (identify_truth.Truth(**{**HIDDEN.__dict__, "viscous": 2.0}), 1, 1),
    "inductance + delay + viscous + unequal motors": (
        identify_truth.Truth(
            **{
                **HIDDEN.__dict__,
                "inductance": 2e-3,
                "viscous": 1.0,
                "torque_scale": (1.0, 0.9, 1.1),
            }
        ),
        2,
        1,
    ),
}


@pytest.fixture(scope="module")
def hidden() -> dict[str, list[Log]]:
    """Per case two 20-s runs of the hidden robot (one batched simulation of all of them)."""
    commands = [design_excitation(GUESS, duration=20, seed=seed).voltage for seed in (21, 22)]
    cases, keys = [], []
    for name, (truth, delay, decimate) in CASES.items():
        for index, voltage in enumerate(commands):
            cases.append(identify_truth.Case(truth, voltage, delay, decimate, seed=30 + index))
            keys.append((name, index))
    runs = identify_truth.simulate_many(cases, 1e-3)
    logs: dict[str, list[Log]] = {name: [] for name in CASES}
    for (name, index), item in zip(keys, runs, strict=True):
        logs[name].append(
            Log(
                name=f"run{index}",
                t=item.t,
                voltage=item.voltage,
                wheel_angle=item.counts.astype(float) * (2 * math.pi / HIDDEN.counts_per_turn),
                counts_per_turn=HIDDEN.counts_per_turn,
            )
        )
    return logs


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_hidden_robot_verdict(hidden: dict[str, list[Log]], case: str, tmp_path: Path) -> None:
    """Exact: consistent and covering; every mismatch: misfit, and no box is written."""
    result = identify(hidden[case], robot=GUESS, fix={"mass": TRUE.mass})
    intervals = result.ci95()
    z = {}
    for name in ("inertia", "torque_constant", "armature_resistance"):
        low, high = intervals[name]  # type: ignore[misc]
        value = result.parameters()[name]
        z[name] = (value - float(getattr(TRUE, name))) / ((high - low) / (2 * Z95))
    print(case, result.diagnostics.verdict, {k: round(v, 1) for k, v in z.items()})
    if case == "exact":
        assert result.diagnostics.verdict == "consistent", result.diagnostics.summary()
        assert max(abs(v) for v in z.values()) < 3.5, z
        box, _ = uncertainty_box(result)
        UncertaintySpec.from_mapping(box, source="box")
        return
    assert result.diagnostics.verdict == "misfit"
    assert max(abs(v) for v in z.values()) > 4, z  # what the verdict is there to warn of
    assert all(
        reason["test"] in ("whiteness", "input-residual") for reason in result.diagnostics.reasons
    )
    with pytest.raises(ValueError, match="no box written: the logs do not fit the model"):
        uncertainty_box(result)


# --- issue 24: identify's hostile inputs -----------------------------------------------------


def _one_error_line(result: Any, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    assert result.output.startswith("error: ") and result.output.count("\n") == 1, result.output
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in result.output, (fragment, result.output)


def _hashes(root: Path) -> dict[str, bytes]:
    return {str(path): path.read_bytes() for path in sorted(root.rglob("*")) if path.is_file()}


def test_refused_before_any_work(played: dict[str, Path], tmp_path: Path) -> None:
    """Each refused in one line naming the option or file, every existing file unchanged."""
    a, b, guess = str(played["a"]), str(played["b"]), str(played["guess"])
    copy = tmp_path / "copy.csv"
    copy.write_bytes(played["a"].read_bytes())
    box = tmp_path / "box.toml"
    (tmp_path / "link.toml").symlink_to(box)
    (tmp_path / "fit.png").write_bytes(b"\x89PNG not really")
    os.mkfifo(tmp_path / "pipe.csv")
    before = _hashes(played["root"]) | _hashes(tmp_path)
    cases = [
        (
            ["identify", a, a],
            ["a.csv (log): the same run as", "a.csv (log);", "count its samples twice"],
        ),
        (["identify", a, str(copy)], ["copy.csv (log): the same run as a.csv"]),
        (["identify", a, b, "--validate", a], ["--validate log", "another run"]),
        (["identify", a, b, "--validate", str(copy)], ["copy.csv (--validate log)"]),
        (
            ["identify", a, b, "--fix", "mass=1e-300"],
            ["--fix mass=1e-300: expected 0.001 to 10000 kg"],
        ),
        (["identify", a, b, "--fix", "inertia=5e9"], ["--fix inertia=5e+09"]),
        (["identify", a, b, "--out", a], ["--out", "the same file as the input LOG"]),
        (
            ["identify", a, b, "--validate", str(copy), "--plot", str(copy)],
            ["--plot", "--validate"],
        ),
        (
            ["identify", a, b, "--robot", guess, "--uncertainty-out", guess],
            ["--uncertainty-out", "--robot"],
        ),
        (
            ["identify", a, b, "--out", str(box), "--uncertainty-out", str(box)],
            ["--out", "--uncertainty-out", "are the same file"],
        ),
        (["identify", a, b, "--out", str(tmp_path / "link.toml")], ["symbolic link"]),
        (["identify", a, b, "--out", "/dev/null"], ["--out /dev/null", "not a regular file"]),
        (["identify", a, b, "--out", str(tmp_path / "fit.png")], ["--out", "--force"]),
        (["identify", a, b, "--plot", str(tmp_path / "fit.txt")], ["--plot", "one of .png"]),
        (["identify", a, b, "--out", str(tmp_path / "no" / "r.toml")], ["--out", "not found"]),
    ]
    for args, fragments in cases:
        _one_error_line(run(*args), *fragments)
    assert _hashes(played["root"]) | _hashes(tmp_path) == before
    assert not box.exists()


def test_logs_with_one_file_name_are_kept_apart(
    played: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``x/log.csv y/log.csv``: two logs, keyed by the path as typed; and --json is standard
    JSON: an unbounded interval end is null, not the non-JSON ``Infinity``."""
    from omni_toolbox.identify.identification import Identification

    original = Identification.to_json

    def with_infinity(self: Identification) -> dict[str, Any]:
        report = original(self)
        report["groups"]["force_gain_arm_over_inertia"]["ci95"][1] = math.inf
        return report

    monkeypatch.setattr(Identification, "to_json", with_infinity)
    paths = []
    for folder, source in (("x", "a"), ("y", "b")):
        (tmp_path / folder).mkdir()
        paths.append(tmp_path / folder / "log.csv")
        paths[-1].write_bytes(played[source].read_bytes())
    result = run("identify", *map(str, paths), "--robot", str(played["guess"]), "--json")
    assert result.exit_code == 0, result.output

    def refuse(constant: str) -> None:
        raise AssertionError(f"not JSON: {constant}")

    report = json.loads(result.output, parse_constant=refuse)
    assert set(report["fit_percent"]) == {str(paths[0]), str(paths[1])}
    assert set(report["diagnostics"]["logs"]) == {str(paths[0]), str(paths[1])}
    assert min(report["fit_percent"].values()) > 99.0
    assert report["groups"]["force_gain_arm_over_inertia"]["ci95"][1] is None


def test_twenty_hertz_log_is_fitted_and_called_a_misfit(
    played: dict[str, Path], tmp_path: Path
) -> None:
    """50 ms (the slowest accepted): no traceback; one RK4 step per sample is not the robot."""
    text = played["a"].read_text().splitlines()
    for name, source in (("slow_a.csv", "a"), ("slow_b.csv", "b")):
        lines = played[source].read_text().splitlines()
        (tmp_path / name).write_text("\n".join([lines[0], *lines[1::50]]) + "\n")
    assert len(text) > 400
    args = ["identify", str(tmp_path / "slow_a.csv"), str(tmp_path / "slow_b.csv")]
    result = run(*args, "--robot", str(played["guess"]), "--fix", "mass=3.5", "--json")
    if result.exit_code == 2:  # refused: then in one line, naming the logs
        _one_error_line(result, "slow_a.csv")
        return
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["diagnostics"]["verdict"] == "misfit"


@pytest.mark.slow
def test_ten_kilohertz_exact_structure_is_consistent() -> None:
    """0.1 ms (the fastest accepted): a wheel turns a fraction of a count per sample, so the
    quantisation error is a sawtooth, not white; the quantisation null must absorb it."""
    runs = []
    for seed in (41, 42):
        excitation = design_excitation(GUESS, duration=4, seed=seed, sample_rate=10_000.0)
        log, _ = play(
            excitation.t, excitation.voltage, robot=TRUE, sensing="encoder", seed=seed,
            disturbances=[WheelFriction(coulomb=COULOMB)], name=f"fast{seed}",
        )  # fmt: skip
        runs.append(log)
    result = identify(runs, robot=GUESS, fix={"mass": TRUE.mass})
    diagnostics = result.diagnostics
    assert diagnostics.verdict == "consistent", diagnostics.summary()
    # The residual is far from white here: the null's lag-1 autocorrelation is large.
    assert max(float(test.null_autocorrelation[0]) for test in diagnostics.tests) > 0.2
    assert max(abs(float(test.autocorrelation[0])) for test in diagnostics.tests) > 0.2
    figure = plot_fit(result)  # the diagnostics plotted beside the fit, the verdict on top
    assert len(figure.axes) == 3 * len(runs)
    assert figure.get_suptitle().startswith("residual diagnostics: consistent")
    labels = [axes.get_ylabel() for axes in figure.axes[:3]]
    assert labels[1] == "residual autocorrelation" and "cross-correlation" in labels[2]


def test_wrapped_counts_and_partial_currents_are_refused(
    played: dict[str, Path], tmp_path: Path
) -> None:
    """A 16-bit counter that wraps, and currents in one log only: one line naming the file."""
    lines = played["a"].read_text().splitlines()
    header = lines[0].split(",")
    column = header.index("count_2")
    rows = [line.split(",") for line in lines[1:]]
    for row in rows[5000:]:
        row[column] = str(int(row[column]) - 65536)
    wrapped = tmp_path / "wrapped.csv"
    wrapped.write_text("\n".join([lines[0], *(",".join(row) for row in rows)]) + "\n")
    result = run("identify", str(wrapped), str(played["b"]), "--robot", str(played["guess"]))
    _one_error_line(
        result, "wrapped.csv: count_2 jumps by -655", "counts from sample 5000 to 5001",
        "wrapped or glitched counter",
    )  # fmt: skip
    with_currents = tmp_path / "currents.csv"
    table = np.loadtxt(played["b"], delimiter=",", skiprows=1)
    write_log(
        with_currents, table[:, 0], table[:, 1:4], counts=table[:, 4:7].astype(np.int64),
        current=table[:, 1:4] / TRUE.armature_resistance,
    )  # fmt: skip
    result = run("identify", str(played["a"]), str(with_currents), "--robot", str(played["guess"]))
    _one_error_line(result, "a.csv: no current columns i_1..i_n, but currents.csv has them")


@pytest.mark.slow
def test_known_input_delay_recovers_the_hidden_robot() -> None:
    """The drives apply each command 2 samples late: a misfit without --delay; with it the
    residuals are white again and the intervals cover the true robot."""
    runs = []
    for seed in (51, 52):
        excitation = design_excitation(GUESS, duration=20, seed=seed)
        late = np.vstack([np.zeros((2, 3)), excitation.voltage[:-2]])
        log, _ = play(
            excitation.t, late, robot=TRUE, sensing="encoder", seed=seed,
            disturbances=[WheelFriction(coulomb=COULOMB)], name=f"late{seed}",
        )  # fmt: skip
        runs.append(Log(log.name, log.t, excitation.voltage, log.wheel_angle, log.counts_per_turn))
    plain = identify(runs, robot=GUESS, fix={"mass": TRUE.mass})
    assert plain.diagnostics.verdict == "misfit"
    delayed = identify(runs, robot=GUESS, fix={"mass": TRUE.mass}, delay=2)
    assert delayed.diagnostics.verdict == "consistent", delayed.diagnostics.summary()
    for name in ("inertia", "torque_constant", "armature_resistance"):
        low, high = delayed.ci95()[name]  # type: ignore[misc]
        z = (delayed.parameters()[name] - float(getattr(TRUE, name))) / ((high - low) / (2 * Z95))
        assert abs(z) < 3.5, (name, z)
        low, high = plain.ci95()[name]  # type: ignore[misc]
        assert not low <= float(getattr(TRUE, name)) <= high or name == "armature_resistance"
    assert any("input delay 2 samples" in note for note in delayed.assumptions)
    _one_error_line(run("identify", "--delay", "-1", "x.csv"), "--delay -1: expected")
    with pytest.raises(ValueError, match="--delay 5000: expected a whole number of samples"):
        identify(runs, robot=GUESS, delay=5000)
