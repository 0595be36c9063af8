"""What ``identify`` prints and plots: the parameters with their intervals, the fit %.

:func:`report_text` is the table the command prints; :func:`plot_fit` draws the
measured and simulated wheel angles of every log (estimation solid, validation
dashed) on a :class:`matplotlib.figure.Figure`, without touching the backend.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from omni_toolbox.identify.identification import Identification
from omni_toolbox.identify.physical import FIXABLE, GROUPS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_fit", "report_text"]

_UNITS = {
    "mass": "kg",
    "inertia": "kg m^2",
    "torque_constant": "N m/A",
    "back_emf_constant": "V s/rad",
    "armature_resistance": "ohm",
}


def report_text(result: Identification) -> str:
    """The human-readable summary: groups, parameters, friction, fit %, what is missing."""
    lines = ["groups (identifiable from voltages and wheel motion):"]
    for name, unit, definition in GROUPS:
        entry = result.groups[name]
        low, high = entry["ci95"]
        state = "" if entry["estimated"] else "  (set by the fixed values)"
        lines.append(
            f"  {name:<28} {entry['value']:<12.6g} 95 % [{low:.6g}, {high:.6g}] {unit}"
            f"  {definition}{state}"
        )
    lines.append("parameters:")
    intervals = result.ci95()
    for name in FIXABLE:
        value = result.parameters()[name]
        interval = intervals[name]
        if name in result.fixed:
            where = "fixed"
        elif interval is None:
            where = "NOT IDENTIFIABLE (value: the --robot guess, moved to fit the groups)"
        else:
            where = f"95 % [{interval[0]:.6g}, {interval[1]:.6g}]"
        lines.append(f"  {name:<28} {value:<12.6g} {_UNITS[name]:<8} {where}")
    lines.append("Coulomb friction per wheel (at the rim):")
    for i, (volts, force) in enumerate(
        zip(result.coulomb_voltage, result.coulomb_force, strict=True)
    ):
        text = f"  wheel {i + 1}: {volts[0]:.4g} V  95 % [{volts[1]:.4g}, {volts[2]:.4g}]"
        if force is not None:
            text += f"  = {force[0]:.4g} N  95 % [{force[1]:.4g}, {force[2]:.4g}]"
        lines.append(text)
    if result.friction_speed is not None:
        value, low, high = result.friction_speed
        lines.append(f"  its rim speed (tanh width): {value:.3g} m/s  95 % [{low:.3g}, {high:.3g}]")
    for title, table in (
        ("fit % (wheel angles), estimation", result.fit_percent),
        ("fit % (wheel angles), validation", result.validation_fit_percent),
        ("fit % (pose)", result.pose_fit_percent),
    ):
        if table:
            lines.append(f"{title}: " + ", ".join(f"{k} {v:.2f}" for k, v in table.items()))
    if result.not_identifiable:
        lines.append(
            f"not identifiable from these logs: {', '.join(result.not_identifiable)}; "
            f"to fix: {result.remedy}"
        )
    lines.append("assumptions:")
    lines += [f"  - {note}" for note in result.assumptions]
    return "\n".join(lines)


def plot_fit(result: Identification, path: str | Path | None = None) -> Figure:
    """Measured (grey) and simulated wheel angles per log; saved to ``path`` if given."""
    from matplotlib.figure import Figure

    logs = list(result.logs) + list(result.validation_logs)
    fits = list(zip(result.fit.simulations, result.fit.zeros, strict=True))
    fits += [(one.simulations[0], one.zeros[0]) for one in result.validation]
    figure = Figure(figsize=(10, 2.6 * len(logs)), layout="constrained")
    axes = figure.subplots(len(logs), 1, squeeze=False)[:, 0]
    for index, (item, log, (sim, zero)) in enumerate(zip(axes, logs, fits, strict=True)):
        held = index >= len(result.logs)
        style = "--" if held else "-"
        for wheel in range(log.n_wheels):
            item.plot(log.t, log.wheel_angle[:, wheel], color="0.6", lw=2.0)  # type: ignore[index]
            item.plot(
                log.t, sim.phi[:, wheel] + zero[wheel], style, lw=1.0, label=f"wheel {wheel + 1}"
            )
        percent = (result.validation_fit_percent if held else result.fit_percent)[log.name]
        kind = "validation" if held else "estimation"
        item.set(
            xlabel="t (s)", ylabel="phi (rad)", title=f"{log.name} ({kind}): fit {percent:.2f} %"
        )
        item.grid(True, alpha=0.3)
        item.legend(fontsize="small", loc="upper right")
    if path is not None:
        figure.savefig(path, dpi=110)
    return figure
