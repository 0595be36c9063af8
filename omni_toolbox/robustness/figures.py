"""The campaign's figure: histograms of the outcomes, built without touching pyplot's state."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from omni_toolbox import controllers
from omni_toolbox.conventions import AXES
from omni_toolbox.robustness.results import CampaignResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_histograms"]


def plot_histograms(result: CampaignResult, path: str | os.PathLike[str] | None = None) -> Figure:
    """Histograms of the peak |e| after the transient, steady |e| and max |s|/Phi per axis.

    Saved to ``path`` if given. Errors spanning more than a decade, the
    error bound's marker included, get log bins on a log axis.

    The figure is a plain :class:`matplotlib.figure.Figure`: no backend is
    selected and pyplot's list of open figures is left alone, so a notebook
    shows it inline and a script's own figures are untouched.
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    # max |e| is the initial offset in most runs; the peak after the transient says more.
    first = (
        ("max |e| (incl. initial offset)", result.max_error)
        if result.peak_error is None
        else ("peak |e| after the transient", result.peak_error)
    )
    quantities = [first, ("steady |e| (last 1 s)", result.steady_error)]
    if controllers.controller(result.controller).boundary_layer:
        quantities.append(("max |s| / Phi", result.s_ratio))
    figure = Figure(figsize=(11, 2.8 * len(quantities)), layout="constrained")
    grid = figure.subplots(len(quantities), 3, squeeze=False)
    units = ("m", "m", "rad")
    for row, (label, values) in enumerate(quantities):
        for col, axis in enumerate(AXES):
            ax = grid[row, col]
            finite = values[:, col][np.isfinite(values[:, col])]
            positive = finite[finite > 0]
            bound = (
                result.error_bound[col]
                if "steady" in label and result.error_bound is not None
                else 0.0
            )
            spread = max(positive.max(), bound) / positive.min() if positive.size else 1.0
            if "Phi" not in label and spread > 10:
                # Errors spread over decades (steady errors ~1e-12 m beside a bound of
                # 5 cm): log bins on a log axis keep the data visible next to the bound.
                bins = np.geomspace(positive.min(), positive.max(), 31)
                ax.hist(positive, bins=bins, color="tab:blue", alpha=0.8)
                ax.set_xscale("log")
                ax.xaxis.set_minor_formatter(NullFormatter())  # labels of 2x, 3x... overlap
            else:
                ax.hist(finite, bins=30, color="tab:blue", alpha=0.8)
            unit = "" if "Phi" in label else f" [{units[col]}]"
            ax.set_xlabel(f"{label}, {axis}{unit}")
            if "Phi" in label:
                ax.axvline(1.0, color="tab:red", linestyle="--", label="|s| = Phi")
            elif "steady" in label and result.error_bound is not None:
                ax.axvline(result.error_bound[col], color="tab:red", linestyle="--", label="bound")
            if col == 0:
                ax.set_ylabel("samples")
    verdict = (
        f": {100 * float(np.mean(result.met_bound)):.1f} % met the designed bound"
        if result.judged
        else ""
    )
    figure.suptitle(
        f"{result.controller.upper()} robustness, {result.samples.size} samples{verdict}"
    )
    if path is not None:
        figure.savefig(path, dpi=110)
    return figure
