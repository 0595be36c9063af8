"""Figures in the layout of the paper's Figs. 4-7, as plain matplotlib figures.

:func:`plot_tracking` draws four panels: the XY path with the command, then the
errors of X and Y (m) and of theta (deg) against time. PID is dashed, ISMC
solid and classical SMC dash-dotted, as in the paper's legends.

The figures are built on :class:`matplotlib.figure.Figure`, not through
pyplot: no backend is selected and pyplot's figure list is left alone, so the
caller's own plotting is untouched and a notebook shows the returned figure inline.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from omni_toolbox.exceptions import ParameterError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from omni_toolbox.simulate import Results

__all__ = ["LINE_STYLES", "plot_tracking"]

LINE_STYLES = {"pid": "--", "ismc": "-", "smc": "-."}
"""Matplotlib line style per controller."""

_LABELS = {"pid": "PID", "ismc": "ISMC", "smc": "SMC"}


def plot_tracking(
    results: Sequence[Results], path: str | Path | None = None, *, title: str = ""
) -> Figure:
    """The Figs. 4-7 layout for one scenario and several controllers; saved to ``path`` if given.

    Raises
    ------
    ParameterError
        If ``results`` is empty.
    """
    if not results:
        raise ParameterError("plot_tracking needs at least one result")
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 7.5), layout="constrained")
    axes = figure.subplots(2, 2)
    path_axes, ex_axes, ey_axes, et_axes = axes.ravel()
    reference = results[0].reference
    path_axes.plot(reference[:, 0], reference[:, 1], color="0.5", lw=2.5, label="command")
    for run in results:
        style = LINE_STYLES.get(run.controller, ":")
        label = _LABELS.get(run.controller, run.controller)
        path_axes.plot(run.pose[:, 0], run.pose[:, 1], style, lw=1.3, label=label)
        ex_axes.plot(run.t, run.error[:, 0], style, label=label)
        ey_axes.plot(run.t, run.error[:, 1], style, label=label)
        et_axes.plot(run.t, [math.degrees(v) for v in run.error[:, 2]], style, label=label)
    path_axes.set(xlabel="X (m)", ylabel="Y (m)", title="path")
    path_axes.set_aspect("equal", adjustable="datalim")
    ex_axes.set(xlabel="t (s)", ylabel="error of X (m)")
    ey_axes.set(xlabel="t (s)", ylabel="error of Y (m)")
    et_axes.set(xlabel="t (s)", ylabel="error of theta (deg)")
    for item in axes.ravel():
        item.grid(True, alpha=0.3)
        item.legend(fontsize="small")
    if title:
        figure.suptitle(title)
    if path is not None:
        figure.savefig(path, dpi=120)
    return figure
