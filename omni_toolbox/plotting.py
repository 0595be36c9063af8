"""Figures of simulated runs, as plain matplotlib figures.

* :func:`plot_tracking`: the layout of the paper's Figs. 4-7, four panels: the
  XY path with the command, then the errors of X and Y (m) and of theta (deg)
  against time. PID is dashed, ISMC solid and classical SMC dash-dotted, as in
  the paper's legends; other runs (a PID with other gains) take the styles and
  labels the caller gives.
* :func:`plot_signals`: its companion, what the paper does not show: the wheel
  voltages of each run against the limit, and the sliding variable ``s`` of eq.
  (49) per axis as a fraction of the boundary layer ``Phi`` of eq. (52), whose
  edge (``|s| = Phi``) is the ISMC's certificate.

The figures are built on :class:`matplotlib.figure.Figure`, not through
pyplot: no backend is selected and pyplot's figure list is left alone, so the
caller's own plotting is untouched and a notebook shows the returned figure inline.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from omni_toolbox.controllers import CONTROLLERS, names
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import ParameterError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from omni_toolbox.simulate import Results

__all__ = ["LINE_STYLES", "SLIDING_CONTROLLERS", "S_FLOOR", "plot_signals", "plot_tracking"]

LINE_STYLES: dict[str, str] = {info.name: info.line_style for info in CONTROLLERS.values()}
"""Matplotlib line style per controller (the registry's)."""

SLIDING_CONTROLLERS = names(boundary_layer=True)
"""Controllers whose ``Results.s`` is a sliding variable with a boundary layer ``Phi``, the
ones the ``|s| / Phi`` panels show (a PID logs ``int e`` there; the super-twisting law has
no ``Phi``)."""

S_FLOOR = 1e-6
"""Bottom of the log-scale ``|s| / Phi`` panels of :func:`plot_signals`; less sits on it."""

_LABELS: dict[str, str] = {info.name: info.label for info in CONTROLLERS.values()}


def _names(
    results: Sequence[Results], labels: Sequence[str] | None, styles: Sequence[str] | None
) -> tuple[list[str], list[str]]:
    """Labels and line styles per run: the given ones, else by controller."""
    for given, what in ((labels, "labels"), (styles, "styles")):
        if given is not None and len(given) != len(results):
            raise ParameterError(
                f"{what} must have one entry per result ({len(results)}), got {len(given)}"
            )
    names = (
        list(labels)
        if labels is not None
        else [_LABELS.get(r.controller, r.controller) for r in results]
    )
    lines = (
        list(styles)
        if styles is not None
        else [LINE_STYLES.get(r.controller, ":") for r in results]
    )
    return names, lines


def plot_tracking(
    results: Sequence[Results],
    path: str | Path | None = None,
    *,
    title: str = "",
    labels: Sequence[str] | None = None,
    styles: Sequence[str] | None = None,
) -> Figure:
    """The Figs. 4-7 layout for one scenario and several runs; saved to ``path`` if given.

    Parameters
    ----------
    results : sequence of Results
        The runs, all of the same scenario.
    path : path, optional
        Where to save the figure (the suffix chooses the format).
    title : str
        Figure title.
    labels, styles : sequence of str, optional
        Legend label and matplotlib line style per run; default by controller
        (:data:`LINE_STYLES`), which cannot tell two PIDs apart.

    Raises
    ------
    ParameterError
        If ``results`` is empty or ``labels``/``styles`` do not match it in length.
    """
    if not results:
        raise ParameterError("plot_tracking needs at least one result")
    names, lines = _names(results, labels, styles)
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 7.5))
    # Fixed margins, not a layout engine: its extra pass costs as much as drawing.
    figure.subplots_adjust(left=0.09, right=0.98, bottom=0.07, top=0.92, hspace=0.25, wspace=0.24)
    axes = figure.subplots(2, 2)
    path_axes, ex_axes, ey_axes, et_axes = axes.ravel()
    reference = results[0].reference
    path_axes.plot(reference[:, 0], reference[:, 1], color="0.5", lw=2.5, label="command")
    for run, label, style in zip(results, names, lines, strict=True):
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


def plot_signals(
    results: Sequence[Results],
    path: str | Path | None = None,
    *,
    phi: Sequence[float],
    title: str = "",
    labels: Sequence[str] | None = None,
    styles: Sequence[str] | None = None,
) -> Figure:
    """Wheel voltages per run and ``s / Phi`` per axis; saved to ``path`` if given.

    The top row has one panel per run: its wheel voltages ``U_C`` (V) against
    time, with the voltage limit dashed. The bottom row has one panel per axis:
    ``|s| / Phi`` of each run with a sliding variable (:data:`SLIDING_CONTROLLERS`),
    dimensionless, on a log scale down to :data:`S_FLOOR`, with the layer's
    edge ``|s| = Phi`` dashed and the peak ``max |s| / Phi`` in the title; a
    PID has no ``s`` and is left out of that row.

    Parameters
    ----------
    results : sequence of Results
        The runs, all of the same scenario.
    path : path, optional
        Where to save the figure.
    phi : 3 floats
        The boundary-layer widths ``Phi`` of eq. (52), m/s, m/s, rad/s; each > 0.
    title, labels, styles
        As for :func:`plot_tracking`.

    Raises
    ------
    ParameterError
        If ``results`` is empty, ``phi`` is not 3 positive numbers, or
        ``labels``/``styles`` do not match ``results`` in length.
    """
    if not results:
        raise ParameterError("plot_signals needs at least one result")
    widths = np.asarray(phi, dtype=float)
    if widths.shape != (3,) or not np.all(widths > 0):
        raise ParameterError(f"phi must be 3 numbers > 0 (m/s, m/s, rad/s), got {list(phi)!r}")
    names, lines = _names(results, labels, styles)
    from matplotlib.figure import Figure
    from matplotlib.ticker import FormatStrFormatter, NullFormatter

    # A fixed grid rather than a layout engine: the engine's extra pass over the log-scale
    # ticks doubled the drawing time, which the design pipeline pays per case.
    figure = Figure(figsize=(11, 6.5))
    count = len(results)
    grid = figure.add_gridspec(
        2, 3 * count, left=0.07, right=0.98, bottom=0.08, top=0.9, hspace=0.38, wspace=1.2
    )
    volt_axes = [figure.add_subplot(grid[0, 3 * k : 3 * k + 3]) for k in range(count)]
    for ax in volt_axes[1:]:
        ax.sharey(volt_axes[0])
    s_axes = [figure.add_subplot(grid[1, count * k : count * k + count]) for k in range(3)]
    for ax, run, label in zip(volt_axes, results, names, strict=True):
        for i in range(run.voltage.shape[1]):
            ax.plot(run.t, run.voltage[:, i], lw=0.8, label=f"u_{i + 1}")
        for sign in (1.0, -1.0):
            ax.axhline(sign * run.voltage_limit, color="0.4", ls="--", lw=0.8)
        ax.set(xlabel="t (s)", title=label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="upper right")
    volt_axes[0].set_ylabel("wheel voltage (V)")
    sliding = [
        (run, label, style)
        for run, label, style in zip(results, names, lines, strict=True)
        if run.controller in SLIDING_CONTROLLERS
    ]
    for col, (ax, axis) in enumerate(zip(s_axes, AXES, strict=True)):
        peak = 0.0
        for run, label, style in sliding:
            ratio = np.abs(run.s[:, col]) / widths[col]
            peak = max(peak, float(np.nanmax(ratio)))
            # Far inside the layer |s| / Phi is of order 1e-3 and changes sign every few
            # samples: on a log scale of the magnitude both that and the edge stay readable.
            ax.semilogy(run.t, np.maximum(ratio, S_FLOOR), style, lw=0.8, label=label)
        ax.axhline(1.0, color="tab:red", ls="--", lw=0.8, label="|s| = Phi")
        ax.set_ylim(bottom=S_FLOOR)
        # Plain "1e-06" labels: the default 10^k labels go through mathtext, which costs
        # seconds per figure on a loaded machine; minor ticks stay unlabelled.
        ax.yaxis.set_major_formatter(FormatStrFormatter("%.0e"))
        ax.yaxis.set_minor_formatter(NullFormatter())
        unit = "rad/s" if axis == "theta" else "m/s"
        ax.set(xlabel="t (s)", ylabel="|s| / Phi" if col == 0 else "")
        ax.set_title(f"{axis}: peak {peak:.3g}, Phi = {widths[col]:.4g} {unit}", fontsize="medium")
        ax.grid(True, alpha=0.3)
        if sliding:
            ax.legend(fontsize="small")
    if title:
        figure.suptitle(title)
    if path is not None:
        figure.savefig(path, dpi=110)
    return figure
