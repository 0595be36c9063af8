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
