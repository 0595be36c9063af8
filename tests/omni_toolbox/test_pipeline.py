"""The whole pipeline (``omni-toolbox design``) on the default robot, end to end."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.app.cli import cli
from omni_toolbox.app.pipeline import (
    STAGES,
    equivalent_pid_gains,
    overshoot,
    peak_after,
    perturbed_case,
    perturbed_plant,
    run_pipeline,
)
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec


@pytest.fixture(scope="module")
def outcome(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    seen: list[str] = []
    result = run_pipeline(out_dir=tmp_path_factory.mktemp("design") / "out", progress=seen.append)
    return result, seen


@pytest.mark.slow
def test_every_stage_runs_in_order_and_passes(outcome) -> None:  # type: ignore[no-untyped-def]
    result, seen = outcome
    assert seen == list(STAGES)
    assert result.passed
    assert set(result.stage_seconds) == set(STAGES)
    equations = {re.match(r"\((\d+)\)", label).group(1) for label, _, _ in result.derivation_checks}  # type: ignore[union-attr]
    assert {str(n) for n in range(1, 10)} <= equations


@pytest.mark.slow
def test_files_written(outcome) -> None:  # type: ignore[no-untyped-def]
    result, _ = outcome
    out: Path = result.out_dir
    assert Gains.from_toml(out / "gains.toml") == result.gains
    for scenario in ("line", "circle"):
        for stem in ("ideal", "encoder", "ideal_perturbed", "paper_"):
            if stem == "paper_":  # the paper's design, beside the chosen one
                assert (out / f"paper_{scenario}_ideal.csv").is_file()
                continue
            assert (out / f"{scenario}_{stem}.png").stat().st_size > 20_000
            assert (out / f"{scenario}_{stem}_signals.png").stat().st_size > 20_000
            header = (out / f"{scenario}_{stem}.csv").read_text().splitlines()[0]
            assert header.startswith("controller,t,x,y,theta,x_des")
            rows = (out / f"{scenario}_{stem}.csv").read_text().splitlines()[1:]
            labels = {row.split(",", 1)[0] for row in rows}
            assert labels == {"pid", "ismc", "pid_equivalent", "sta"}
    for kind in ("ismc", "pid"):
        for name in (
            f"omni_{kind}.h",
            f"omni_{kind}.c",
            "Makefile",
            "CMakeLists.txt",
            "example/main.c",
        ):
            assert (out / "c" / kind / name).is_file()


@pytest.mark.slow
def test_report_tells_the_story(outcome) -> None:  # type: ignore[no-untyped-def]
    result, _ = outcome
    text = result.report.read_text()
    for heading in (
        "## 1. Derivation",
        "## 2. Gains",
        "## 3. Simulation",
        "## 4. How much of ISMC's advantage comes from its equivalent gains",
        "## 5. Generated C",
    ):
        assert heading in text
    for image in re.findall(r"!\[[^]]*\]\(([^)]+)\)", text):
        assert (result.out_dir / image).is_file()
    assert "In plain words:" in text
    spec = next(line for line in text.splitlines() if "; spec: " in line)
    assert "natural frequency omega_n = 10 rad/s" in spec and spec.count("T_s = 0.001 s") == 1
    assert "alpha = " not in spec and "kappa = 0.1" not in spec.replace("T_s rho / Phi", "")
    assert "layer ratio kappa = T_s rho / Phi = 0.1" in spec
    assert "with one sample of delay" in text and "sinusoidal s only" not in text
    assert "dashed lines at +-1" not in text and "`pid_equivalent`" in text
    assert text.count("=> PASSED") == 4  # ISMC and PID, double and float


@pytest.mark.slow
def test_nominal_ismc_has_no_overshoot_and_pid_does(outcome) -> None:  # type: ignore[no-untyped-def]
    # zeta = 1: the nominal PD error response never crosses zero, and ISMC follows it
    # (s(0) = 0); the PID integrates the initial error and overshoots. The paper's design
    # from its step start (the reproduction runs).
    result, _ = outcome
    line = next(
        c
        for c in result.paper_cases
        if c.scenario == "line" and c.plant == "nominal" and c.sensing == "ideal"
    )
    assert max(line.overshoot["ismc"]) < 1e-3
    assert max(line.overshoot["pid"]) > 5e-3


def test_equivalent_pid_gains() -> None:
    gains = Gains.default()
    equivalent = equivalent_pid_gains(gains)
    for axis, twin in zip(gains.axes, equivalent.axes, strict=True):
        assert (twin.kp_pid, twin.ki_pid, twin.kd_pid) == axis.equivalent_pid
        assert (twin.kp, twin.kd, twin.rho, twin.phi) == (axis.kp, axis.kd, axis.rho, axis.phi)


def test_perturbed_plant_is_the_weak_corner() -> None:
    robot, box = RobotParams.default(), UncertaintySpec.default()
    weak = perturbed_plant(robot, box)
    assert weak.mass == pytest.approx(robot.mass * (1 + box.mass))
    assert weak.inertia == pytest.approx(robot.inertia * (1 + box.inertia))
    assert weak.torque_constant == pytest.approx(robot.torque_constant * (1 - box.torque_constant))
    assert weak.armature_resistance == pytest.approx(
        robot.armature_resistance * (1 + box.armature_resistance)
    )
    assert weak.wheel_radius == pytest.approx(robot.wheel_radius * (1 + box.wheel_radius))
    assert weak.force_gain < robot.force_gain


def test_perturbed_plant_scales_the_back_emf_constant_by_its_own_value() -> None:
    # K_b and K_t scale by the same factor; a robot whose K_b differs from K_t keeps its
    # own K_b: 0.03 at -10 % is 0.027 (not K_t's 0.026 * 0.9 = 0.0234).
    robot = dataclasses.replace(
        RobotParams.default(), torque_constant=0.026, back_emf_constant=0.03
    )
    weak = perturbed_plant(robot, UncertaintySpec(torque_constant=0.1))
    assert weak.torque_constant == pytest.approx(0.0234, rel=1e-12)
    assert weak.back_emf_constant == pytest.approx(0.027, rel=1e-12)
    assert weak.back_emf_constant == pytest.approx(
        UncertaintySpec(torque_constant=0.1)
        .perturb(robot, {"torque_constant": -1.0})
        .back_emf_constant
    )


def test_overshoot_measures_the_swing_past_zero() -> None:
    import numpy as np

    class Run:
        error = np.array([[0.1, -0.2, 0.0], [0.05, 0.03, 0.01], [-0.02, 0.01, -0.04]])

    assert overshoot(Run()) == pytest.approx((0.02, 0.03, 0.0))  # type: ignore[arg-type]


def test_cli_rejects_mixed_specs_and_a_file_as_out(tmp_path: Path) -> None:
    runner = CliRunner()
    mixed = runner.invoke(cli, ["design", "--omega-n", "10", "--zeta", "1", "--crossover", "5"])
    assert mixed.exit_code == 2
    assert "give one spec form" in mixed.output
    partial = runner.invoke(cli, ["design", "--settling-time", "1"])
    assert partial.exit_code == 2
    assert "--settling-time needs --overshoot" in partial.output
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = runner.invoke(cli, ["design", "--out", str(blocker)])
    assert result.exit_code == 2


@pytest.mark.slow
def test_initial_error_is_the_scenario_offset_and_separate_from_the_later_peak(outcome) -> None:  # type: ignore[no-untyped-def]
    import numpy as np

    from omni_toolbox.scenarios import scenario

    result, _ = outcome
    assert result.paper_cases and all(case.start == "step" for case in result.paper_cases)
    for case in result.paper_cases:
        paper = scenario(case.scenario)
        offset = np.abs(paper.trajectory.evaluate(np.array([0.0])).pose[0] - paper.initial_pose)
        assert case.initial_error == pytest.approx(tuple(offset), rel=1e-12)
        assert case.transient_end == pytest.approx(
            tuple(a.transient.settling_time for a in result.choice.paper.axes)
        )
        for label, run in case.runs.items():
            assert case.peak_after_transient[label] == peak_after(run, case.transient_end)
            # Once the start is over the error is a fraction of the initial offset.
            assert max(np.divide(case.peak_after_transient[label], offset)) < 0.5
    text = result.report.read_text()
    assert "| initial error abs(e(0)), x [m] | 0.0865 | 0.0865 | 0.0865 |" in text
    assert "max error" not in text


@pytest.mark.slow
def test_report_states_the_plants_the_sensing_and_the_units(outcome) -> None:  # type: ignore[no-untyped-def]
    result, _ = outcome
    text = result.report.read_text()
    weak = result.perturbed.robot
    assert f"| mass | 6 | {weak.mass:.4g} | +20.0 % | kg |" in text
    assert f"| armature_resistance | 7.1 | {weak.armature_resistance:.4g} | +20.0 % | ohm |" in text
    assert "F_x = 2 N, F_y = 0 N, M = 0.2 N m" in text
    assert "model-based observer" in text and "2000 counts per wheel turn" in text
    delta = [axis.bounds.delta for axis in result.design.axes]
    phi = result.gains.column("phi")
    bound = [axis.bounds.error_bound for axis in result.design.axes]
    for label, values, units in (
        ("delta used (eq. (51))", delta, ("m/s^2", "m/s^2", "rad/s^2")),
        ("Phi (eq. (52))", phi, ("m/s", "m/s", "rad/s")),
        ("error bound ||h||_1 Phi", bound, ("m", "m", "rad")),
    ):
        cells = " | ".join(f"{v:.4g} {u}" for v, u in zip(values, units, strict=True))
        assert f"| {label} | {cells} |" in text
    # One derivation row per equation.
    for number in (1, 5, 9, 49, 52):
        assert text.count(f"\n| ({number}) |") == 1
    # Every case plots the equivalent PID and the super-twisting law beside ISMC and the PID.
    assert all(set(case.runs) == {"pid", "ismc", "pid_equivalent", "sta"} for case in result.cases)
    assert (
        "| metric | PID (tuned) | ISMC | PID (ISMC-equivalent gains) | STA (super-twisting) |"
        in text
    )
    assert ", super-twisting " in text  # its chattering beside the others' (encoder cases)


def test_peak_after_the_transient_against_a_closed_form() -> None:
    import numpy as np

    t = np.linspace(0.0, 2.0, 2001)
    decay = np.exp(-3.0 * t)

    class Run:
        pass

    run = Run()
    run.t = t  # type: ignore[attr-defined]
    run.error = np.stack([0.1 * decay, -0.2 * decay, 0.3 * np.cos(2 * np.pi * t)], axis=1)  # type: ignore[attr-defined]
    x, y, theta = peak_after(run, (0.5, 1.0, 0.75))  # type: ignore[arg-type]
    assert x == pytest.approx(0.1 * np.exp(-1.5), rel=1e-12)
    assert y == pytest.approx(0.2 * np.exp(-3.0), rel=1e-12)
    assert theta == pytest.approx(0.3, rel=1e-12)  # cos(2 pi t) = 1 again at t = 1
    assert np.isnan(peak_after(run, (5.0, 0.0, 0.0))[0])  # type: ignore[arg-type]


def test_perturbed_case_carries_the_largest_loads() -> None:
    box = UncertaintySpec(force=3.0, torque=0.4)
    case = perturbed_case(RobotParams.default(), box)
    assert case.load == (3.0, 0.0, 0.4)
    assert case.robot == perturbed_plant(RobotParams.default(), box)


@pytest.mark.slow
def test_design_is_certified_by_default_and_says_why_this_one(outcome) -> None:  # type: ignore[no-untyped-def]
    # No spec: the shaped start at the paper's omega_n 10 certifies on the default robot and
    # box, with a smaller proven steady error than the fastest certified step start.
    import numpy as np

    result, _ = outcome
    design = result.design
    assert design.certified and design.start == "shaped"
    assert design.gains.spec["omega_n"] == 10.0 and design.gains.spec["start"] == "shaped"
    assert Gains.from_toml(result.out_dir / "gains.toml").certified is True
    assert design.initial_error == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    fastest = next(o for o in result.choice.options if o.label.startswith("fastest"))
    assert fastest.certified and fastest.design.gains.spec["omega_n"] < 10.0
    assert max(design.sampled.steady_error[:2]) < fastest.steady
    text = result.report.read_text()
    opening = text.split("## Robot")[0]
    assert opening.startswith("# omni-toolbox design report\n\n**Certified.** For every plant")
    assert (
        "with the shaped start (joined by" in opening and "## How this design was chosen" in opening
    )
    assert "fastest certified step start (omega_n" in opening
    # The runs of the certified design: every wheel within the limit, |s| <= Phi (measured).
    for case in result.cases:
        assert case.start == "shaped" and max(case.s_over_phi) <= 1.0
        if case.sensing == "ideal":  # (the simulator clips at the limit: below it, never at it)
            assert case.metrics["ismc"].saturation_time == 0.0
            assert float(np.max(np.abs(case.runs["ismc"].voltage))) < 0.99 * 24.0
    assert "### line, perturbed plant, ideal sensing, shaped start" in text


@pytest.mark.slow
def test_the_papers_design_is_shown_beside_it_not_certified(outcome) -> None:  # type: ignore[no-untyped-def]
    # The default robot on the paper's paths from the step start: x and y would need more
    # than its drives give; the report shows that design marked not certified, and why.
    result, _ = outcome
    robot = result.robot
    certificate = result.choice.paper.certificate
    assert not result.choice.paper.certified and not certificate.certified
    # Authority along x at rest, closed form 3 b_1 V with b_1 = n K_t / (2 R_w M_t R_a).
    b_1 = (
        robot.gear_ratio
        * robot.torque_constant
        / (2 * robot.wheel_radius * robot.mass * robot.armature_resistance)
    )
    assert certificate.authority[0] == pytest.approx(3 * b_1 * robot.voltage_limit, rel=1e-12)
    text = result.report.read_text()
    opening = text.split("## Robot")[0]
    assert "from the paper's step start) is simulated beside it" in opening
    assert certificate.reason in opening and certificate.reason.startswith("not certified")
    paper = text.split("## 3b. The paper's design from its step start")[1].split("## 4.")[0]
    assert "Nothing here is certified" in paper
