"""What a campaign reports: the three fractions, standard JSON, and a design that is not met.

The JSON is written by ``omni_toolbox.app.outputs.to_json`` (non-finite figures as null)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from design.tune import tune
from omni_toolbox.app.cli.robustness import designed_error_bound
from omni_toolbox.app.outputs import to_json
from omni_toolbox.disturbances import ConstantLoad
from omni_toolbox.metrics import compute_metrics
from omni_toolbox.params import RobotParams
from omni_toolbox.robustness import (
    CampaignResult,
    CampaignSamples,
    run_campaign,
    sample_campaign,
    summary,
    summary_table,
)
from omni_toolbox.scenarios import SCENARIOS
from omni_toolbox.simulate import simulate
from omni_toolbox.uncertainty import UncertaintySpec

BOUND = (0.01, 0.01, 0.1)


def _result(s_ratio: np.ndarray, steady: np.ndarray, controller: str = "ismc") -> CampaignResult:
    count = s_ratio.shape[0]
    samples = CampaignSamples(
        factors={"mass": np.ones(count)},
        loads=np.zeros((count, 3)),
        initial_poses=np.zeros((count, 3)),
    )
    return CampaignResult(
        samples,
        controller,
        max_error=np.ones((count, 3)),
        rms_error=np.ones((count, 3)),
        s_ratio=s_ratio,
        steady_error=steady,
        peak_voltage=np.ones(count),
        error_bound=BOUND,
        controller_steps=count,
    )


def test_the_fractions_are_counted_separately_and_jointly() -> None:
    # Sample 0 meets both; 1 stays in the layer but misses the error bound (a saturated run);
    # 2 leaves the layer with a small error; 3 misses both; 4 sits exactly on both limits.
    s_ratio = np.array(
        [[0.1, 0.2, 0.3], [0.1, 0.1, 0.1], [1.2, 0.1, 0.1], [0.5, 3.0, 0.1], [1.0, 1.0, 1.0]]
    )
    steady = np.array(
        [
            [0.001, 0.002, 0.01],
            [0.001, 0.05, 0.01],
            [0.001, 0.001, 0.001],
            [0.02, 0.001, 0.2],
            [0.01, 0.01, 0.1],
        ]
    )
    result = _result(s_ratio, steady)
    info = summary(result)
    # By hand: layer met by 0, 1, 4; error bound by 0, 2, 4; both by 0 and 4.
    assert info["fraction_met_layer"] == pytest.approx(3 / 5)
    assert info["fraction_met_error_bound"] == pytest.approx(3 / 5)
    assert info["fraction_met_bound"] == pytest.approx(2 / 5)
    table = summary_table(result)
    assert "met |s| <= Phi throughout:        60.0 %" in table
    assert "met the steady error bound:       60.0 %" in table
    assert "met both (the designed bound):    40.0 %" in table


def test_the_json_is_standard_with_diverged_runs() -> None:
    # A run that diverged: NaN and inf in its outcomes. Strict JSON has neither.
    s_ratio = np.array([[0.1, 0.1, 0.1], [np.nan, np.inf, 0.1]])
    steady = np.array([[0.001, 0.001, 0.01], [np.inf, np.nan, 0.01]])
    info = summary(_result(s_ratio, steady))
    text = to_json(info)  # what robustness --json and robustness.json hold
    parsed = json.loads(text, parse_constant=lambda name: pytest.fail(f"non-standard {name}"))
    assert parsed["s_over_phi"]["max"][1] is None
    assert parsed["steady_error"]["max"][0] is None
    # A diverged run meets nothing: NaN and inf compare as not within the bound.
    assert parsed["fraction_met_layer"] == 0.5 and parsed["fraction_met_bound"] == 0.5
    for value in parsed["worst_case"].values():
        assert value is None or np.isfinite(value)


def test_a_pid_campaign_has_no_fractions_and_standard_json() -> None:
    info = summary(_result(np.full((2, 3), np.nan), np.full((2, 3), 0.001), controller="pid"))
    assert info["fraction_met_layer"] is None and info["fraction_met_bound"] is None
    json.loads(to_json(info), parse_constant=lambda name: pytest.fail(f"non-standard {name}"))


@pytest.mark.slow
def test_a_saturated_design_stays_in_the_layer_and_still_misses_the_bound() -> None:
    # The default design run on drives limited to 3 V: |s| stays far inside the layer, the
    # steady error does not (the anti-windup changes the integral that s measures). The
    # campaign must count such a run as not meeting the design. Checked against one run
    # simulated alone.
    robot = RobotParams.default()
    box = UncertaintySpec.default()
    gains = tune(robot, uncertainty=box, allow_saturation=True).gains
    weak_drives = dataclasses.replace(robot, voltage_limit=3.0)
    line = SCENARIOS["line"]
    drawn = sample_campaign(box, line, samples=3, seed=2)
    bound = designed_error_bound(gains)
    result = run_campaign(
        drawn, line, robot=weak_drives, gains=gains, duration=2.5, workers=1, error_bound=bound
    )
    info = summary(result)
    assert info["fraction_met_layer"] == 1.0
    assert info["fraction_met_error_bound"] == 0.0 and info["fraction_met_bound"] == 0.0
    fx, fy, torque = (float(v) for v in drawn.loads[0])
    single = simulate(
        "ismc",
        line,
        robot=weak_drives,
        gains=gains,
        duration=2.5,
        initial_pose=tuple(drawn.initial_poses[0]),
        plant_robot=box.perturb(
            robot,
            {k: (float(v[0]) - 1.0) / getattr(box, k) for k, v in drawn.factors.items()},
        ),
        disturbances=[ConstantLoad(fx=fx, fy=fy, m=torque)],
    )
    steady = compute_metrics(single.t, single.error, single.voltage, single.voltage_limit)
    assert np.max(np.abs(single.s) / np.asarray(gains.column("phi"))) < 1.0
    assert steady.steady_state_error[1] > bound[1]
    np.testing.assert_allclose(result.steady_error[0], steady.steady_state_error, rtol=1e-9)


def test_peak_after_transient_is_reported_and_steady_errors_get_a_log_axis() -> None:
    from omni_toolbox.robustness import plot_histograms

    tiny = np.full((4, 3), 1e-12) * np.arange(1, 5)[:, None]
    base = _result(np.full((4, 3), 0.5), tiny)
    result = dataclasses.replace(
        base, peak_error=np.full((4, 3), 0.01), transient_end=(0.58, 0.58, 0.58)
    )
    info = summary(result)
    assert info["peak_error_after_transient"]["median"] == pytest.approx([0.01] * 3)
    assert info["transient_end"] == [0.58, 0.58, 0.58]
    table = summary_table(result)
    assert "peak |e| after transient [m]" in table and "2 % settling time" in table
    assert summary(base)["peak_error_after_transient"] is None
    figure = plot_histograms(result)
    axes = figure.axes
    assert "peak |e| after the transient" in axes[0].get_xlabel()
    steady = axes[3]
    assert steady.get_xscale() == "log"  # 1e-12 m beside a bound of centimetres
    low, high = steady.get_xlim()
    assert low < 2e-12 and high >= BOUND[0]
