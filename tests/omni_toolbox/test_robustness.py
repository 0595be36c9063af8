"""The Monte Carlo campaign: sampling, agreement with single runs, executors, the CLI."""

from __future__ import annotations

import dataclasses
import json
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from design.tune import tune
from omni_toolbox.app.cli import cli
from omni_toolbox.app.cli.robustness import designed_error_bound
from omni_toolbox.disturbances import ConstantLoad
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.metrics import compute_metrics
from omni_toolbox.params import RobotParams
from omni_toolbox.robustness import (
    DEFAULT_POSE_SPREAD,
    run_campaign,
    sample_campaign,
    summary,
    summary_table,
)
from omni_toolbox.scenarios import SCENARIOS
from omni_toolbox.simulate import simulate
from omni_toolbox.uncertainty import UncertaintySpec

ROBOT = RobotParams.default()
SPEC = UncertaintySpec.default()
LINE = SCENARIOS["line"]
SHORT = 2.5  # s: a 1-s steady window after the transient (2 % settling at 0.6 s)


@pytest.fixture(scope="module")
def gains():  # type: ignore[no-untyped-def]
    # The default box saturates the default drives: measured, not certified.
    return tune(ROBOT, uncertainty=SPEC, allow_saturation=True).gains


def test_samples_stay_in_the_box() -> None:
    drawn = sample_campaign(SPEC, LINE, samples=500, seed=3)
    for name, factor in drawn.factors.items():
        err = getattr(SPEC, name)
        assert np.all(np.abs(factor - 1) <= err)
        assert np.ptp(factor) > err  # spread over the box, not a constant
    assert np.all(np.hypot(drawn.loads[:, 0], drawn.loads[:, 1]) <= SPEC.force)
    assert np.all(np.abs(drawn.loads[:, 2]) <= SPEC.torque)
    offsets = np.abs(drawn.initial_poses - np.asarray(LINE.initial_pose))
    assert np.all(offsets <= np.asarray(DEFAULT_POSE_SPREAD) + 1e-15)


def test_sampling_is_reproducible() -> None:
    first = sample_campaign(SPEC, LINE, samples=20, seed=7)
    second = sample_campaign(SPEC, LINE, samples=20, seed=7)
    np.testing.assert_array_equal(first.loads, second.loads)
    other = sample_campaign(SPEC, LINE, samples=20, seed=8)
    assert not np.array_equal(first.loads, other.loads)


def test_plants_apply_the_factors() -> None:
    drawn = sample_campaign(SPEC, LINE, samples=4, seed=1)
    plants = drawn.plants(ROBOT)
    np.testing.assert_allclose(plants.mass, ROBOT.mass * drawn.factors["mass"])
    # K_t and K_b are one physical constant: they move together.
    np.testing.assert_allclose(
        plants.back_emf_constant, ROBOT.torque_constant * drawn.factors["torque_constant"]
    )
    np.testing.assert_array_equal(plants.body_radius, ROBOT.body_radius)


def test_bad_sample_count() -> None:
    with pytest.raises(ParameterError, match="samples must be a whole number >= 1, got 0"):
        sample_campaign(SPEC, LINE, samples=0)


def test_campaign_matches_single_runs(gains) -> None:  # type: ignore[no-untyped-def]
    # The independent path: each sample's plant built by UncertaintySpec.perturb (the one
    # perturbation of the core) from the drawn factors, simulated alone by simulate() and
    # measured by compute_metrics. A robot whose K_b differs from K_t shows whether the
    # campaign scales K_b by its own value.
    robot = dataclasses.replace(ROBOT, back_emf_constant=0.03)
    drawn = sample_campaign(SPEC, LINE, samples=3, seed=11)
    bound = (0.01, 0.02, 0.03)
    result = run_campaign(
        drawn, LINE, robot=robot, gains=gains, duration=SHORT, workers=1, error_bound=bound
    )
    for k in range(3):
        fractions = {
            name: (float(v[k]) - 1.0) / getattr(SPEC, name) for name, v in drawn.factors.items()
        }
        plant = SPEC.perturb(robot, fractions)
        load = ConstantLoad(fx=drawn.loads[k, 0], fy=drawn.loads[k, 1], m=drawn.loads[k, 2])
        single = simulate(
            "ismc",
            LINE,
            robot=robot,
            plant_robot=plant,
            gains=gains,
            disturbances=[load],
            duration=SHORT,
            initial_pose=tuple(drawn.initial_poses[k]),
        )
        figures = compute_metrics(single.t, single.error, single.voltage, single.voltage_limit)
        np.testing.assert_allclose(result.max_error[k], figures.max_error, rtol=1e-9)
        np.testing.assert_allclose(result.rms_error[k], figures.rms, rtol=1e-9)
        np.testing.assert_allclose(result.steady_error[k], figures.steady_state_error, rtol=1e-9)
        assert result.peak_voltage[k] == pytest.approx(figures.peak_voltage, rel=1e-9)
        # After the transient: the PD design's 2 % settling time, e.g. 0.5834 s at omega 10.
        assert result.transient_end is not None and result.peak_error is not None
        for axis in range(3):
            window = single.t >= result.transient_end[axis]
            peak = np.max(np.abs(single.error[window, axis]))
            assert result.peak_error[k, axis] == pytest.approx(peak, rel=1e-9)
        phi = np.asarray(gains.column("phi"))
        np.testing.assert_allclose(
            result.s_ratio[k], np.max(np.abs(single.s), axis=0) / phi, rtol=1e-9, atol=1e-15
        )
        met = bool(np.all(np.array(figures.steady_state_error) <= bound))
        assert bool(result.met_error_bound[k]) == met
    assert result.error_bound == bound
    assert result.controller_steps == 3 * (round(SHORT / gains.sample_time) + 1)


def test_default_design_meets_its_bound(gains) -> None:  # type: ignore[no-untyped-def]
    drawn = sample_campaign(SPEC, LINE, samples=40, seed=5)
    result = run_campaign(
        drawn,
        LINE,
        robot=ROBOT,
        gains=gains,
        duration=SHORT,
        workers=1,
        error_bound=designed_error_bound(gains),
    )
    assert result.met_bound.all()
    assert np.all(result.s_ratio <= 1.0)
    info = summary(result)
    assert info["fraction_met_bound"] == 1.0
    assert "met both (the designed bound):    100.0 %" in summary_table(result)


def test_executors_agree(gains) -> None:  # type: ignore[no-untyped-def]
    drawn = sample_campaign(SPEC, LINE, samples=6, seed=2)
    local = run_campaign(drawn, LINE, robot=ROBOT, gains=gains, duration=SHORT, workers=1)
    with ThreadPoolExecutor(max_workers=2) as pool:
        pooled = run_campaign(drawn, LINE, robot=ROBOT, gains=gains, duration=SHORT, executor=pool)
    np.testing.assert_array_equal(local.max_error, pooled.max_error)
    np.testing.assert_array_equal(local.steady_error, pooled.steady_error)


@pytest.mark.slow
def test_process_pool_agrees(gains) -> None:  # type: ignore[no-untyped-def]
    drawn = sample_campaign(SPEC, LINE, samples=6, seed=2)
    local = run_campaign(drawn, LINE, robot=ROBOT, gains=gains, duration=SHORT, workers=1)
    pooled = run_campaign(drawn, LINE, robot=ROBOT, gains=gains, duration=SHORT, workers=2)
    np.testing.assert_array_equal(local.rms_error, pooled.rms_error)


@pytest.mark.slow
def test_dask_local_cluster(gains, tmp_path) -> None:  # type: ignore[no-untyped-def]
    distributed = pytest.importorskip("distributed")
    import dask

    drawn = sample_campaign(SPEC, LINE, samples=4, seed=2)
    local = run_campaign(drawn, LINE, robot=ROBOT, gains=gains, duration=SHORT, workers=1)
    with (
        # Dask's scratch space in the test's folder, not a dask-scratch-space left in /tmp.
        dask.config.set({"temporary-directory": str(tmp_path)}),
        distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False) as cluster,
        distributed.Client(cluster) as client,
    ):
        executor = client.get_executor()
        remote = run_campaign(
            drawn, LINE, robot=ROBOT, gains=gains, duration=SHORT, executor=executor
        )
    np.testing.assert_array_equal(local.max_error, remote.max_error)


def test_pid_has_no_layer_ratio(gains) -> None:  # type: ignore[no-untyped-def]
    drawn = sample_campaign(SPEC, LINE, samples=2, seed=2)
    result = run_campaign(
        drawn, LINE, robot=ROBOT, gains=gains, controller="pid", duration=SHORT, workers=1
    )
    assert np.all(np.isnan(result.s_ratio))
    info = summary(result)
    assert info["s_over_phi"] is None
    # The designed bound is the ISMC's: no pass fraction for a PID (not a false 0 %).
    assert info["fraction_met_bound"] is None and info["fraction_met_layer"] is None
    assert "n/a (the bound is the ISMC's)" in summary_table(result)


def test_bad_options(gains) -> None:  # type: ignore[no-untyped-def]
    drawn = sample_campaign(SPEC, LINE, samples=2)
    with pytest.raises(ParameterError, match="controller must be one of ismc, pid, smc"):
        run_campaign(drawn, LINE, robot=ROBOT, gains=gains, controller="lqr")
    with pytest.raises(ParameterError, match="duration must be > 1 s"):
        run_campaign(drawn, LINE, robot=ROBOT, gains=gains, duration=0.5)
    with pytest.raises(ParameterError, match="error_bound must be 3 finite numbers >= 0"):
        run_campaign(drawn, LINE, robot=ROBOT, gains=gains, error_bound=(1.0, -1.0, 1.0))


def test_without_an_error_bound_the_steady_errors_are_not_judged(gains) -> None:  # type: ignore[no-untyped-def]
    drawn = sample_campaign(SPEC, LINE, samples=2, seed=4)
    result = run_campaign(drawn, LINE, robot=ROBOT, gains=gains, duration=SHORT, workers=1)
    info = summary(result)
    assert info["error_bound"] is None and info["fraction_met_bound"] is None
    assert info["fraction_met_layer"] == 1.0
    assert "met the steady error bound:       n/a (no error bound given)" in summary_table(result)
    with pytest.raises(ParameterError, match="without error_bound"):
        _ = result.met_bound


def test_cli_json_and_figures(tmp_path: Path) -> None:
    args = ["robustness", "--samples", "5", "--duration", str(SHORT), "--workers", "1"]
    result = CliRunner().invoke(cli, [*args, "--json", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert info["samples"] == 5
    assert set(info) >= {"max_error", "rms_error", "s_over_phi", "fraction_met_bound", "worst_case"}
    assert (tmp_path / "robustness.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "robustness.json").read_text())["samples"] == 5
    assert math.isfinite(info["worst_case"]["mass_factor"])


def test_cli_bad_uncertainty_file(tmp_path: Path) -> None:
    path = tmp_path / "unc.toml"
    path.write_text("mass = 0.2\nmasss = 0.1\n")
    result = CliRunner().invoke(cli, ["robustness", "--uncertainty", str(path)])
    assert result.exit_code == 2
    assert "unknown key 'masss'" in result.output


def test_plan_refuses_what_does_not_fit_and_says_what_would() -> None:
    from omni_toolbox.exceptions import WorkLimitError
    from omni_toolbox.robustness.budget import BYTES_PER_SAMPLE, plan_campaign

    memory = 2 * 2**30  # 2 GiB available: 1 GiB for the campaign
    plan = plan_campaign(1000, steps=4001, workers=None, memory=memory)
    assert plan.chunk == 100 and plan.chunks == 10
    with pytest.raises(WorkLimitError, match=r"at most \d+ samples fit") as refused:
        plan_campaign(10_000_000, steps=4001, workers=None, memory=memory)
    fit = int(str(refused.value).split("at most ")[1].split()[0])
    # The count it names does fit.
    assert plan_campaign(fit, steps=4001, workers=None, memory=memory).estimated_bytes <= 2**30
    assert fit * BYTES_PER_SAMPLE < 2**30


def test_plan_caps_workers_and_shrinks_chunks_of_long_runs() -> None:
    from omni_toolbox.robustness.budget import CHUNK_BYTES, plan_campaign, usable_cores

    assert plan_campaign(20, steps=4001, workers=1000, memory=2**40).workers == min(
        usable_cores(), 1
    )  # 20 samples are one chunk: one worker is all that is useful
    many = plan_campaign(10_000, steps=4001, workers=1000, memory=2**40)
    assert many.workers == usable_cores()
    long = plan_campaign(10, steps=600_001, workers=None, memory=2**40)
    assert long.chunk * 10 * 600_001 * 3 * 8 <= max(CHUNK_BYTES, 10 * 600_001 * 24)
    assert long.chunks == 10 // long.chunk + (10 % long.chunk > 0)


def test_an_impossible_sample_count_is_refused_before_anything_is_drawn() -> None:
    from omni_toolbox.exceptions import WorkLimitError

    # 10^12 samples would be 88 TB of draws: a WorkLimitError, not a MemoryError or a hang.
    with pytest.raises(WorkLimitError, match="samples 1000000000000"):
        sample_campaign(SPEC, LINE, samples=10**12)
