"""The Figs. 4-7 layout."""

from __future__ import annotations

import pytest

from omni_toolbox import simulate as sim
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.params import RobotParams
from omni_toolbox.plotting import S_FLOOR, plot_signals, plot_tracking
from omni_toolbox.scenarios import scenario


def test_four_panels_with_pid_dashed_and_ismc_solid(tmp_path) -> None:
    runs = [
        sim.simulate(kind, scenario("circle"), robot=RobotParams.default(), duration=0.5)
        for kind in ("pid", "ismc")
    ]
    figure = plot_tracking(runs, tmp_path / "fig.png")
    assert (tmp_path / "fig.png").stat().st_size > 10_000
    panels = figure.axes
    assert len(panels) == 4
    assert panels[0].get_xlabel() == "X (m)" and panels[3].get_ylabel() == "error of theta (deg)"
    styles = {line.get_label(): line.get_linestyle() for line in panels[1].get_lines()}
    assert styles == {"PID": "--", "ISMC": "-"}
    # theta in degrees.
    theta_line = panels[3].get_lines()[0]
    assert theta_line.get_ydata()[0] == pytest.approx(-8.125)
    with pytest.raises(ParameterError):
        plot_tracking([])


def test_figures_leave_the_backend_and_pyplot_alone() -> None:
    # In a fresh interpreter: the library must not switch the user's backend (it did, to Agg)
    # nor register its figures with pyplot (a script's plt.show() would show them).
    import os
    import subprocess
    import sys

    code = """
import types
import matplotlib
matplotlib.use("pdf")
import numpy as np
from omni_toolbox.plotting import S_FLOOR, plot_signals, plot_tracking
from omni_toolbox.robustness import plot_histograms
from omni_toolbox.robustness.results import CampaignResult
from omni_toolbox.robustness.sampling import CampaignSamples
t = np.linspace(0.0, 1.0, 11)
run = types.SimpleNamespace(controller="ismc", t=t, pose=np.zeros((11, 3)),
                            reference=np.zeros((11, 9)), error=np.ones((11, 3)))
plot_tracking([run])
samples = CampaignSamples(factors={"mass": np.ones(4)}, loads=np.zeros((4, 3)),
                          initial_poses=np.zeros((4, 3)))
ones = np.ones((4, 3))
plot_histograms(CampaignResult(samples, "ismc", ones, ones, ones, ones, np.ones(4),
                               (1.0, 1.0, 1.0), 4))
import matplotlib.pyplot as plt
print(matplotlib.get_backend(), plt.get_fignums())
"""
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=False, env=env
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["pdf", "[]"]


def test_tracking_labels_and_styles_tell_two_pids_apart() -> None:
    runs = [
        sim.simulate("pid", scenario("line"), robot=RobotParams.default(), duration=0.2)
        for _ in range(2)
    ]
    figure = plot_tracking(runs, labels=["PID (tuned)", "PID (other)"], styles=["--", ":"])
    styles = {line.get_label(): line.get_linestyle() for line in figure.axes[1].get_lines()}
    assert styles == {"PID (tuned)": "--", "PID (other)": ":"}
    with pytest.raises(ParameterError, match="labels must have one entry per result"):
        plot_tracking(runs, labels=["only one"])


def test_signals_show_the_voltages_and_s_over_phi(tmp_path) -> None:
    import numpy as np

    robot = RobotParams.default()
    runs = [
        sim.simulate(kind, scenario("line"), robot=robot, duration=0.3) for kind in ("pid", "ismc")
    ]
    phi = (0.2, 0.3, 6.0)
    figure = plot_signals(runs, tmp_path / "signals.png", phi=phi, title="line")
    assert (tmp_path / "signals.png").stat().st_size > 10_000
    panels = figure.axes
    assert len(panels) == 2 + 3  # one voltage panel per run, one s panel per axis
    pid_volts, ismc_volts = panels[0], panels[1]
    assert [ax.get_title() for ax in (pid_volts, ismc_volts)] == ["PID", "ISMC"]
    # Each wheel's voltage as simulated, and the limit at +-24 V.
    wheel_lines = [line for line in ismc_volts.get_lines() if line.get_label().startswith("u_")]
    assert len(wheel_lines) == 3
    np.testing.assert_array_equal(wheel_lines[1].get_ydata(), runs[1].voltage[:, 1])
    limits = sorted(
        line.get_ydata()[0] for line in ismc_volts.get_lines() if line.get_label().startswith("_")
    )
    assert limits == [-robot.voltage_limit, robot.voltage_limit]
    # The s panels: |s| / Phi of the ISMC only (a PID's s is its integral), log scale.
    for axis, ax in enumerate(panels[2:]):
        curves = [line for line in ax.get_lines() if line.get_label() == "ISMC"]
        assert len(curves) == 1 and ax.get_yscale() == "log"
        expected = np.maximum(np.abs(runs[1].s[:, axis]) / phi[axis], S_FLOOR)
        np.testing.assert_allclose(curves[0].get_ydata(), expected, rtol=1e-15)
        edge = [line for line in ax.get_lines() if line.get_label() == "|s| = Phi"]
        assert edge[0].get_ydata()[0] == 1.0
        peak = float(np.max(np.abs(runs[1].s[:, axis])) / phi[axis])
        assert f"peak {peak:.3g}" in ax.get_title()


def test_signals_reject_bad_input() -> None:
    run = sim.simulate("ismc", scenario("line"), robot=RobotParams.default(), duration=0.05)
    with pytest.raises(ParameterError, match="phi must be 3 numbers > 0"):
        plot_signals([run], phi=(0.2, 0.0, 1.0))
    with pytest.raises(ParameterError, match="phi must be 3 numbers"):
        plot_signals([run], phi=(0.2, 1.0))
    with pytest.raises(ParameterError, match="at least one result"):
        plot_signals([], phi=(1.0, 1.0, 1.0))
