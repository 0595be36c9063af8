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

__all__ = ["plot_fit", "report_text", "robot_text"]

_UNITS = {
    "mass": "kg",
    "inertia": "kg m^2",
    "torque_constant": "N m/A",
    "back_emf_constant": "V s/rad",
    "armature_resistance": "ohm",
}


MISFIT_NOTE = (
    "the intervals are the model's statistical intervals only: the residual diagnostics say "
    "the robot is not the model (misfit), so they are NOT 95 % intervals of the true values"
)
"""What the text and ``--json`` (``ci95_meaning``) say of the intervals under a misfit."""


def robot_text(result: Identification) -> str:
    """The identified robot as TOML (:meth:`RobotParams.to_toml`'s keys), with the verdict
    of the residual diagnostics in its header comment (comments are ignored on load)."""
    import tomli_w

    diagnostics = result.diagnostics
    header = [
        "# robot identified by omni-toolbox identify from "
        + ", ".join(log.name for log in result.logs),
        f"# residual diagnostics: {diagnostics.verdict}",
    ]
    if diagnostics.misfit:
        header.append("# " + diagnostics.summary())
        header.append(f"# {MISFIT_NOTE}")
    if result.viscous_friction is not None:
        header.append(
            "# viscous rim friction identified (not in this file: eq. (9) has no such term): "
            f"{result.viscous_friction['voltage_per_rim_speed']:.6g} V s/m per rim speed; "
            "the --uncertainty-out box carries it as a load"
        )
    return "\n".join(header) + "\n" + tomli_w.dumps(result.robot.to_dict())


def _diagnostic_lines(result: Identification) -> list[str]:
    diagnostics = result.diagnostics
    lines = [f"residual diagnostics: {diagnostics.verdict.upper()}"]
    if diagnostics.misfit:
        from omni_toolbox.identify.diagnostics import describe

        lines += [f"  - {describe(reason)}" for reason in diagnostics.reasons[:6]]
        if len(diagnostics.reasons) > 6:
            lines.append(f"  - and {len(diagnostics.reasons) - 6} more (--json lists them)")
        lines.append(f"  {MISFIT_NOTE}; no uncertainty box is written")
    else:
        lines.append(f"  {diagnostics.summary()}")
    for test in diagnostics.tests:
        lines.append(
            f"  {test.log} ({test.role}) wheel {test.wheel}"
            f"{' current' if test.quantity == 'current' else ''}: "
            f"Ljung-Box p {test.ljung_box_p:.2g}, "
            f"max |autocorrelation| {max(abs(test.autocorrelation)):.3f} (99 % band "
            f"{test.band:.3f}), input-residual max z {max(test.cross_z):.2f} "
            f"(p {min(test.cross_p):.2g})"
        )
    return lines


def report_text(result: Identification) -> str:
    """The human-readable summary: groups, parameters, friction, fit %, what is missing,
    the residual diagnostics and their verdict."""
    level = "model 95 %" if result.diagnostics.misfit else "95 %"
    lines = ["groups (identifiable from voltages and wheel motion):"]
    for name, unit, definition in GROUPS:
        entry = result.groups[name]
        low, high = entry["ci95"]
        state = "" if entry["estimated"] else "  (set by the fixed values)"
        lines.append(
            f"  {name:<28} {entry['value']:<12.6g} {level} [{low:.6g}, {high:.6g}] {unit}"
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
            where = f"{level} [{interval[0]:.6g}, {interval[1]:.6g}]"
        lines.append(f"  {name:<28} {value:<12.6g} {_UNITS[name]:<8} {where}")
    lines.append("Coulomb friction per wheel (at the rim):")
    for i, (volts, force) in enumerate(
        zip(result.coulomb_voltage, result.coulomb_force, strict=True)
    ):
        text = f"  wheel {i + 1}: {volts[0]:.4g} V  {level} [{volts[1]:.4g}, {volts[2]:.4g}]"
        if force is not None:
            text += f"  = {force[0]:.4g} N  {level} [{force[1]:.4g}, {force[2]:.4g}]"
        lines.append(text)
    if result.friction_speed is not None:
        value, low, high = result.friction_speed
        lines.append(
            f"  its rim speed (tanh width): {value:.3g} m/s  {level} [{low:.3g}, {high:.3g}]"
        )
    viscous = result.viscous_friction
    if viscous is not None:
        low, high = viscous["voltage_per_rim_speed_ci95"]
        text = (
            f"viscous rim friction (every wheel): {viscous['voltage_per_rim_speed']:.4g} V s/m  "
            f"{level} [{low:.4g}, {high:.4g}]"
        )
        if viscous["value"] is not None:
            low, high = viscous["ci95"]
            text += f"  = {viscous['value']:.4g} N s/m  {level} [{low:.4g}, {high:.4g}]"
        lines.append(text)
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
    lines += _diagnostic_lines(result)
    lines.append("assumptions:")
    lines += [f"  - {note}" for note in result.assumptions]
    return "\n".join(lines)


def plot_fit(result: Identification, path: str | Path | None = None) -> Figure:
    """Per log (rows): measured (grey) and simulated wheel angles; the residual
    autocorrelation per wheel with its 99 % band (dotted: what quantisation alone
    leaves); the cross-correlation of each wheel's voltage with its residual and
    its 99 % band. The title of the figure is the verdict. Saved to ``path`` if given."""
    from matplotlib.figure import Figure

    logs = list(result.logs) + list(result.validation_logs)
    fits = list(zip(result.fit.simulations, result.fit.zeros, strict=True))
    fits += [(one.simulations[0], one.zeros[0]) for one in result.validation]
    figure = Figure(figsize=(16, 2.8 * len(logs)), layout="constrained")
    grid = figure.subplots(len(logs), 3, squeeze=False, width_ratios=[2.2, 1, 1])
    tests = {
        (test.log, test.wheel): test
        for test in result.diagnostics.tests
        if test.quantity == "wheel_angle"  # the currents' tests are in the text and JSON
    }
    for index, (row, log, (sim, zero)) in enumerate(zip(grid, logs, fits, strict=True)):
        held = index >= len(result.logs)
        style = "--" if held else "-"
        item, auto, cross = row
        for wheel in range(log.n_wheels):
            item.plot(log.t, log.wheel_angle[:, wheel], color="0.6", lw=2.0)  # type: ignore[index]
            line = item.plot(
                log.t, sim.phi[:, wheel] + zero[wheel], style, lw=1.0, label=f"wheel {wheel + 1}"
            )[0]
            test = tests[(log.name, wheel + 1)]
            lags = range(1, len(test.autocorrelation) + 1)
            auto.plot(lags, test.autocorrelation, "o-", ms=2, lw=0.8, color=line.get_color())
            auto.plot(lags, test.null_autocorrelation, ":", lw=0.8, color=line.get_color())
            own = test.cross[wheel]
            cross.plot(test.cross_lags, own, "o-", ms=2, lw=0.8, color=line.get_color())
            band = float(test.cross_band[wheel])
            cross.axhspan(-band, band, color=line.get_color(), alpha=0.08)
        band = tests[(log.name, 1)].band
        auto.axhspan(-band, band, color="0.5", alpha=0.2, label="99 % band (white)")
        percent = (result.validation_fit_percent if held else result.fit_percent)[log.name]
        kind = "validation" if held else "estimation"
        item.set(
            xlabel="t (s)", ylabel="phi (rad)", title=f"{log.name} ({kind}): fit {percent:.2f} %"
        )
        auto.set(xlabel="lag (samples)", ylabel="residual autocorrelation")
        cross.set(xlabel="lag (samples)", ylabel="u_i / residual_i cross-correlation")
        for axes in row:
            axes.grid(True, alpha=0.3)
        item.legend(fontsize="small", loc="upper right")
        auto.legend(fontsize="small", loc="upper right")
    figure.suptitle(f"residual diagnostics: {result.diagnostics.summary()[:160]}", fontsize=9)
    if path is not None:
        figure.savefig(path, dpi=110)
    return figure
