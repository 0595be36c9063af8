"""``report.md`` of ``omni-toolbox design``: gains, margins, bounds, metrics and figures.

The report is plain Markdown with the figures embedded by relative path, so it
reads the same in a browser, an editor or a repository viewer. Its numbers come
from the :class:`~omni_toolbox.app.results.PipelineResult`; nothing is
recomputed here beyond formatting and the comparisons of
:mod:`omni_toolbox.app.comparison`. Every quantity carries its unit; where
the axes differ (m against rad) the unit is in the cell.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omni_toolbox.app.comparison import (
    MATERIAL_IMPROVEMENT,
    NUMERICAL_ZERO,
    advantage_from_gains,
)
from omni_toolbox.app.markdown import fmt, table
from omni_toolbox.app.report_advantage import advantage_section
from omni_toolbox.app.report_choice import choice_section, paper_result
from omni_toolbox.app.report_sections import (
    certificate_lines,
    certificate_table,
    derivation_section,
)
from omni_toolbox.app.report_simulation import ROBOT_UNITS, paper_section, simulation_section
from omni_toolbox.conventions import AXES

if TYPE_CHECKING:
    from omni_toolbox.app.results import PipelineResult

__all__ = [
    "MATERIAL_IMPROVEMENT",
    "NUMERICAL_ZERO",
    "advantage_from_gains",
    "write_report",
]

_AXIS_UNITS = ("m", "m", "rad")


def _fmt_poles(poles: Sequence[Sequence[float]]) -> str:
    """Poles given as ``[re, im]`` pairs (``design.report``), as ``a +- bj``."""
    cells = []
    for re, im in poles:
        sign = "+" if im > 0 else "-"
        cells.append(f"{re:.4g}" if im == 0 else f"{re:.4g} {sign} {abs(im):.4g}j")
    return ", ".join(cells)


def _pairs(mapping: dict[str, Any]) -> str:
    """``key = value, ...`` for a flat record (spec, uncertainty)."""
    return ", ".join(f"{key} = {fmt(value)}" for key, value in mapping.items())


_SPEC_NAMES = {
    "method": ("spec form", ""),
    "omega_n": ("natural frequency omega_n", "rad/s"),
    "zeta": ("damping ratio zeta", ""),
    "settling_time": ("2 % settling time", "s"),
    "overshoot": ("overshoot", "%"),
    "q_e": ("LQR weight on e", ""),
    "q_de": ("LQR weight on e'", ""),
    "r": ("LQR weight on U", ""),
    "crossover": ("gain crossover", "rad/s"),
    "phase_margin": ("phase margin", "deg"),
    "sample_time": ("sample time T_s", "s"),
    "alpha": ("PID integral pole / omega_n (alpha)", ""),
    "kappa": ("layer ratio kappa = T_s rho / Phi", ""),
    "margin": ("rho margin over delta (rho = (1 + margin) delta + eta)", ""),
    "eta": ("reaching term eta", "m/s^2, rad/s^2"),
    "bound": ("bound", ""),
    "delta": ("delta", "m/s^2, m/s^2, rad/s^2"),
    "velocity_envelope": ("velocity envelope", "m/s, m/s, rad/s"),
    "voltage": ("voltage range covered", "V"),
    "scenarios": ("design scenarios", ""),
    "start": ("start", ""),
    "join_time": ("join time per scenario", "s"),
}
"""Readable names and units of the spec record's keys (``design.report.design_json``)."""


def _spec_text(spec: dict[str, Any]) -> str:
    """The spec record in words: ``natural frequency omega_n = 10 rad/s; ...`` (no T_s)."""
    parts = []
    for key, value in spec.items():
        if key == "sample_time":
            continue  # stated just before the spec
        name, unit = _SPEC_NAMES.get(key, (key, ""))
        if isinstance(value, list | tuple):
            text = ", ".join(v if isinstance(v, str) else fmt(v) for v in value)
        else:
            text = value if isinstance(value, str) else fmt(value)
        parts.append(f"{name} = {text}" + (f" {unit}" if unit else ""))
    return "; ".join(parts)


def _robot_section(result: PipelineResult) -> list[str]:
    rows = [
        (name, value, ROBOT_UNITS.get(name, "")) for name, value in result.robot.to_dict().items()
    ]
    return [
        "## Robot",
        "",
        "The nominal robot the controllers use. The built-in default is an",
        "assumption: the paper publishes no parameters.",
        "",
        *table(["field", "value", "unit"], rows),
    ]


def _units(*units: str) -> tuple[str, str, str]:
    """Per-axis units: one for all three, or x/y and theta."""
    return (units[0], units[0], units[0]) if len(units) == 1 else (units[0], units[0], units[1])


_GAIN_ROWS: tuple[tuple[str, str, tuple[str, str, str]], ...] = (
    ("K_p (eq. (47))", "kp", _units("1/s^2")),
    ("K_d (eq. (47))", "kd", _units("1/s")),
    ("delta used (eq. (51))", "delta", _units("m/s^2", "rad/s^2")),
    ("rho (eq. (52))", "rho", _units("m/s^2", "rad/s^2")),
    ("Phi (eq. (52))", "phi", _units("m/s", "rad/s")),
    ("T_s rho / Phi", "kappa", _units("")),
    ("error bound ||h||_1 Phi", "error_bound", _units("m", "rad")),
    (
        "peak |e| if s were a sinusoid of amplitude Phi (Phi / K_d)",
        "error_bound_peak",
        _units("m", "rad"),
    ),
    ("PID K_p (eq. (36))", "kp_pid", _units("1/s^2")),
    ("PID K_i (eq. (36))", "ki_pid", _units("1/s^3")),
    ("PID K_d (eq. (36))", "kd_pid", _units("1/s")),
    ("PD poles, continuous", "poles_continuous", _units("rad/s")),
    ("PD poles, sampled with one sample of delay (z)", "poles_discrete", _units("")),
    ("damping, continuous", "damping_continuous", _units("")),
    ("settling time 2 %", "settling_time", _units("s")),
    ("overshoot", "overshoot_percent", _units("%")),
    ("gain margin, continuous", "gain_margin", _units("")),
    ("phase margin, continuous", "phase_margin_deg", _units("deg")),
    ("gain margin, sampled + delay", "gain_margin_discrete", _units("")),
    ("phase margin, sampled + delay", "phase_margin_discrete_deg", _units("deg")),
)


def _cell(value: Any, unit: str, *, poles: bool = False) -> str:
    text = _fmt_poles(value) if poles else fmt(value)
    return f"{text} {unit}".rstrip()


def _design_section(result: PipelineResult) -> list[str]:
    from design.report import design_json

    data = design_json(result.design)
    rows = [
        (
            label,
            *(
                _cell(v, u, poles=key.startswith("poles"))
                for v, u in zip(data[key], units, strict=True)
            ),
        )
        for label, key, units in _GAIN_ROWS
    ]
    equivalent = data["equivalent_pid"]
    for label, key, unit in (
        ("equivalent PID K_p", "kp", "1/s^2"),
        ("equivalent PID K_i", "ki", "1/s^3"),
        ("equivalent PID K_d", "kd", "1/s"),
        ("equivalent PID phase margin, sampled", "phase_margin_discrete_deg", "deg"),
        ("equivalent PID gain margin, sampled", "gain_margin_discrete", ""),
    ):
        rows.append((label, *(_cell(v, unit) for v in equivalent[key])))
    envelope = ", ".join(
        f"{v:.4g} {u}"
        for v, u in zip(data["velocity_envelope"], ("m/s", "m/s", "rad/s"), strict=True)
    )
    return [
        "## 2. Gains (python-control)",
        "",
        f"Sample time T_s = {data['sample_time']:g} s; spec: {_spec_text(data['spec'])}; "
        f"uncertainty box (relative errors; force in N, torque in N m): "
        f"{_pairs(data['uncertainty'])}.",
        f"delta by the {data['bound_method']} bound (`design.tune`, `--bound`; why: the "
        f"certificate below), over velocities up to {envelope} "
        f"({result.design.envelope_source})"
        + (
            "; the error velocity is inside the layer's loop."
            if data["bound_method"] == "layer"
            else "."
        ),
        "Written to `gains.toml`.",
        "",
        *table(["quantity", *AXES], rows),
        *certificate_table(result),
    ]


def _export_section(result: PipelineResult) -> list[str]:
    lines = [
        "## 5. Generated C",
        "",
        "In `c/ismc/` and `c/pid/`: the CasADi-generated laws with their C API, a Makefile "
        "and a CMakeLists.txt each, verified against the Python controllers:",
        "",
    ]
    for report in result.exports:
        text = report.format().rstrip()
        if not Path(report.directory).resolve().is_relative_to(result.out_dir.resolve()):
            # The other precision is exported and checked in a scratch directory, since removed.
            text = text.replace(str(report.directory), "a scratch export with the same inputs")
        lines += ["```", text, "```", ""]
    return lines


def _timing_section(result: PipelineResult) -> list[str]:
    rows = [(stage, f"{seconds:.2f}") for stage, seconds in result.stage_seconds.items()]
    return ["## Stage times", "", *table(["stage", "s"], rows)]


def write_report(result: PipelineResult, path: Path) -> Path:
    """Write ``report.md`` for ``result`` to ``path`` and return the path."""
    lines = [
        "# omni-toolbox design report",
        "",
        *certificate_lines(result, where="opening"),
        *choice_section(result),
        "Integral sliding mode control (Kao, Chiou and Ho, ASCC 2011) designed for one "
        "robot by `omni-toolbox design`. Everything here was computed by that command; "
        f"checks: {'all passed' if result.passed else 'SOME FAILED'}.",
        "",
        *_robot_section(result),
        *derivation_section(result),
        *_design_section(result),
        *simulation_section(result),
        *paper_section(result),
        *advantage_section(paper_result(result) or result),
        *_export_section(result),
        *_timing_section(result),
    ]
    path.write_text("\n".join(lines))
    return path
