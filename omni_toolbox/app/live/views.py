"""What the page writes: the verdict sentence, the figures' frame, the poles and loops tables.

Pure functions of a design's data (``tune --json``'s, :func:`.engine.compute_design`),
used by :mod:`.page` and :mod:`.layout`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from bokeh.plotting import figure

from omni_toolbox import controllers
from omni_toolbox.app.live import engine
from omni_toolbox.app.live.inputs import LiveInputs

__all__ = [
    "AXES",
    "COLOURS",
    "loops_table",
    "new_figure",
    "options_list",
    "pole_columns",
    "verdict_sentence",
]

COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
"""One colour per axis or run, in order."""
AXES = ("x", "y", "theta")


def _join(names: tuple[str, ...]) -> str:
    return " and ".join(names)


def verdict_sentence(
    inputs: LiveInputs, design: Any, data: dict[str, Any], fix: engine.FixResult | None
) -> str:
    """The certificate in one sentence (plain text; the page shows it in bold)."""
    certificate = design.certificate
    needed = list(certificate.voltage_needed)
    worst = int(np.argmax(needed))
    limit = certificate.voltage_limit
    scenarios = _join(certificate.scenarios)
    if certificate.certified:
        bound = data.get("steady_error_bound") or [math.nan] * 3
        return (
            f"Certified: for every plant of the box with loads within its bounds, on {scenarios}, "
            f"|s_k| <= Phi at every sample, no wheel needs more than {needed[worst]:.4g} V "
            f"of {limit:g} V (wheel {worst + 1}) and |e| in the last second stays within "
            f"{bound[0] * 1e3:.3g} mm, {bound[1] * 1e3:.3g} mm, {bound[2] * 1e3:.3g} mrad."
        )
    if fix is None:
        remedy = "searching for a bandwidth that certifies ..."
    elif fix.inputs is None:
        remedy = fix.message
    else:
        remedy = f"{fix.inputs.command()} certifies."
    if certificate.saturating_wheels:
        wheel = certificate.saturating_wheels[0]
        axes = [AXES.index(a) for a in certificate.limiting_axes if a in AXES]
        axis = (
            f"; axis {AXES[axes[0]]} may ask {certificate.demand[axes[0]]:.4g}, the drives give "
            f"{certificate.authority[axes[0]]:.4g} (m/s^2 or rad/s^2) at rest"
            if axes
            else ""
        )
        return (
            f"Not certified: wheel {wheel} may need up to {needed[wheel - 1]:.4g} V of "
            f"{limit:g} V on {scenarios} (worst case over the box){axis}; {remedy}"
        )
    reason = certificate.reason.removeprefix("not certified: ")
    return f"Not certified: {reason}; {remedy}"


def new_figure(title: str, x_label: str, y_label: str, **options: Any) -> Any:
    plot = figure(
        title=title,
        height=options.pop("height", 220),
        width=options.pop("width", 400),
        toolbar_location=None,
        x_axis_label=x_label,
        y_axis_label=y_label,
        **options,
    )
    return plot


def options_list(values: Any) -> Any:
    """A Select's options (Bokeh's property type is narrower than a list of str)."""
    return list(values)


def pole_columns(per_axis: list[Any]) -> dict[str, list[Any]]:
    re: list[float] = []
    im: list[float] = []
    axis: list[str] = []
    colour: list[str] = []
    for index, poles in enumerate(per_axis):
        for pole in poles:
            value = complex(*pole) if isinstance(pole, list | tuple) else complex(pole)
            re.append(value.real)
            im.append(value.imag)
            axis.append(AXES[index])
            colour.append(COLOURS[index])
    return {"re": re, "im": im, "axis": axis, "colour": colour}


def _number(value: Any, digits: int = 4) -> str:
    if value is None:
        return "inf"
    return f"{float(value):.{digits}g}"


def loops_table(data: dict[str, Any]) -> str:
    """Margins of the PD loop (python-control) and the PID gains, per axis."""
    pid = data[controllers.PID.name]
    equivalent = data["equivalent_pid"]
    head = (
        "<tr><th>axis</th><th>Kp</th><th>Kd</th><th>phase margin (deg)</th>"
        "<th>sampled</th><th>gain margin, sampled</th><th>crossover (rad/s)</th>"
        "<th>PID kp, ki, kd</th><th>equivalent PID kp, ki, kd</th></tr>"
    )
    rows = []
    for i, axis in enumerate(AXES):
        rows.append(
            f"<tr><td>{axis}</td><td>{_number(data['kp'][i])}</td><td>{_number(data['kd'][i])}</td>"
            f"<td>{_number(data['phase_margin_deg'][i])}</td>"
            f"<td>{_number(data['phase_margin_discrete_deg'][i])}</td>"
            f"<td>{_number(data['gain_margin_discrete'][i])}</td>"
            f"<td>{_number(data['crossover'][i])}</td>"
            f"<td>{_number(pid['kp'][i])}, {_number(pid['ki'][i])}, {_number(pid['kd'][i])}</td>"
            f"<td>{_number(equivalent['kp'][i])}, {_number(equivalent['ki'][i])}, "
            f"{_number(equivalent['kd'][i])}</td></tr>"
        )
    return (
        "<b>Loops</b> (the PD loop (K_d s + K_p)/s^2, continuous and sampled with one sample of "
        "delay; the comparison PID of eq. (36) and the ISMC's equivalent PID inside its "
        f"boundary layer)<table>{head}{''.join(rows)}</table>"
    )
