"""The Figs. 4-7 layout."""

from __future__ import annotations

import pytest

from omni_toolbox import simulate as sim
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.params import RobotParams
from omni_toolbox.plotting import plot_tracking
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
from omni_toolbox.plotting import plot_tracking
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
