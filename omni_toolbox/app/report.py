"""``report.md`` of ``omni-toolbox design``: gains, margins, bounds, metrics and figures.

The report is plain Markdown with the figures embedded by relative path, so it
reads the same in a browser, an editor or a repository viewer. Its numbers come
from the :class:`~omni_toolbox.app.results.PipelineResult`; nothing is recomputed here.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omni_toolbox.conventions import AXES

if TYPE_CHECKING:
    from omni_toolbox.app.results import PipelineResult, SimulationCase

__all__ = ["advantage_from_gains", "write_report"]

_LABELS = {"pid": "PID (tuned)", "ismc": "ISMC", "pid_equivalent": "PID (ISMC-equivalent gains)"}


def _fmt(value: Any) -> str:
    """A cell: numbers to 4 significant digits, lists joined, None (a JSON inf margin) as inf."""
    if value is None:
        return "inf"
    if isinstance(value, list | tuple):
        return ", ".join(_fmt(v) for v in value)
    if isinstance(value, float):
        return "inf" if math.isinf(value) else f"{value:.4g}"
    return str(value)


def _fmt_poles(poles: Sequence[Sequence[float]]) -> str:
    """Poles given as ``[re, im]`` pairs (``design.report``), as ``a +- bj``."""
    cells = []
    for re, im in poles:
        sign = "+" if im > 0 else "-"
        cells.append(f"{re:.4g}" if im == 0 else f"{re:.4g} {sign} {abs(im):.4g}j")
    return ", ".join(cells)


def _pairs(mapping: dict[str, Any]) -> str:
    """``key = value, ...`` for a flat record (spec, uncertainty)."""
    return ", ".join(f"{key} = {_fmt(value)}" for key, value in mapping.items())


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(cell) for cell in row) + " |" for row in rows]
    return [*lines, ""]


MATERIAL_IMPROVEMENT = 0.05
"""ISMC must beat the tuned PID by this fraction of the PID's value for a share to be given."""
NUMERICAL_ZERO = 1e-9
"""Values below this (m, rad, s) count as zero: both controllers at the integration floor."""


def advantage_from_gains(values: dict[str, Sequence[float]], axis: int) -> float | None:
    """Share of ISMC's improvement over the tuned PID that the equivalent PID also gets.

    ``values`` maps ``"pid"``, ``"ismc"`` and ``"pid_equivalent"`` to one metric
    per axis (lower is better). The share is ``(m_pid - m_equivalent) /
    (m_pid - m_ismc)`` on ``axis``. None when it would mean nothing: a value is
    not finite (a run that never settles), both PID and ISMC are at
    :data:`NUMERICAL_ZERO`, or ISMC is not better than the PID by at least
    :data:`MATERIAL_IMPROVEMENT`.
    """
    pid, ismc, equivalent = (values[k][axis] for k in ("pid", "ismc", "pid_equivalent"))
    if not all(math.isfinite(v) for v in (pid, ismc, equivalent)):
        return None
    if max(abs(pid), abs(ismc)) < NUMERICAL_ZERO:
        return None
    gain = pid - ismc
    if not gain > MATERIAL_IMPROVEMENT * abs(pid):
        return None
    return float((pid - equivalent) / gain)


def _robot_section(result: PipelineResult) -> list[str]:
    rows = [(name, value) for name, value in result.robot.to_dict().items()]
    return [
        "## Robot",
        "",
        "The nominal robot the controllers use (SI units). The built-in default is an",
        "assumption: the paper publishes no parameters.",
        "",
        *_table(["field", "value"], rows),
    ]


def _derivation_section(result: PipelineResult) -> list[str]:
    failed = [label for label, ok, _ in result.derivation_checks if not ok]
    verdict = "all passed" if not failed else f"FAILED: {', '.join(failed)}"
    rows = [
        (label, "ok" if ok else "FAILED", detail) for label, ok, detail in result.derivation_checks
    ]
    return [
        "## 1. Derivation (SymPy)",
        "",
        f"Eqs. (1)-(9) and the ISMC law derived symbolically and checked against the numeric "
        f"model: {verdict}.",
        "",
        *_table(["check", "result", "detail"], rows),
    ]


_GAIN_ROWS = (
    ("K_p [1/s^2]", "kp"),
    ("K_d [1/s]", "kd"),
    ("delta used (eq. (51); see the bound above)", "delta"),
    ("rho (eq. (52))", "rho"),
    ("Phi (eq. (52))", "phi"),
    ("T_s rho / Phi", "kappa"),
    ("error bound ||h||_1 Phi", "error_bound"),
    ("Phi / K_d", "error_bound_peak"),
    ("PID K_p", "kp_pid"),
    ("PID K_i", "ki_pid"),
    ("PID K_d", "kd_pid"),
    ("PD poles, continuous", "poles_continuous"),
    ("PD poles, sampled (z)", "poles_discrete"),
    ("damping, continuous", "damping_continuous"),
    ("settling time [s]", "settling_time"),
    ("overshoot [%]", "overshoot_percent"),
    ("gain margin, continuous", "gain_margin"),
    ("phase margin, continuous [deg]", "phase_margin_deg"),
    ("gain margin, sampled + delay", "gain_margin_discrete"),
    ("phase margin, sampled + delay [deg]", "phase_margin_discrete_deg"),
)


def _design_section(result: PipelineResult) -> list[str]:
    from design.report import design_json

    data = design_json(result.design)
    rows = [
        (label, *(_fmt_poles(v) if key.startswith("poles") else v for v in data[key]))
        for label, key in _GAIN_ROWS
    ]
    equivalent = data["equivalent_pid"]
    rows += [
        ("equivalent PID K_p", *equivalent["kp"]),
        ("equivalent PID K_i", *equivalent["ki"]),
        ("equivalent PID K_d", *equivalent["kd"]),
        ("equivalent PID phase margin, sampled [deg]", *equivalent["phase_margin_discrete_deg"]),
        ("equivalent PID gain margin, sampled", *equivalent["gain_margin_discrete"]),
    ]
    return [
        "## 2. Gains (python-control)",
        "",
        f"Sample time T_s = {data['sample_time']:g} s; spec: {_pairs(data['spec'])}; "
        f"uncertainty box: {_pairs(data['uncertainty'])}.",
        f"delta by the {data['bound_method']} bound (`design.tune`, `--bound`), over "
        f"velocities up to {_fmt(data['velocity_envelope'])} ({result.design.envelope_source}).",
        "Written to `gains.toml`.",
        "",
        *_table(["quantity", *AXES], rows),
    ]


_METRIC_ROWS = (
    ("IAE", "iae", True),
    ("RMS error", "rms", True),
    ("max error", "max_error", True),
    ("steady error (last 1 s)", "steady_state_error", True),
    ("settling time [s]", "settling_time", True),
    ("effort [V^2 s]", "effort", False),
    ("chattering [V]", "chattering", False),
    ("peak voltage [V]", "peak_voltage", False),
    ("time in saturation [s]", "saturation_time", False),
)


def _metrics_table(case: SimulationCase) -> list[str]:
    labels = list(case.metrics)
    rows: list[list[Any]] = []
    for title, name, per_axis in _METRIC_ROWS:
        if per_axis:
            for i, axis in enumerate(AXES):
                rows.append(
                    [f"{title}, {axis}", *(getattr(case.metrics[k], name)[i] for k in labels)]
                )
        else:
            rows.append([title, *(getattr(case.metrics[k], name) for k in labels)])
    for i, axis in enumerate(AXES):
        rows.append([f"overshoot, {axis}", *(case.overshoot[k][i] for k in labels)])
    for i, axis in enumerate(AXES):
        cells = [case.s_over_phi[i] if k == "ismc" else "n/a" for k in labels]
        rows.append([f"max abs(s)/Phi, {axis}", *cells])
    return _table(["metric (m, rad)", *(_LABELS.get(k, k) for k in labels)], rows)


def _certificate_scope(result: PipelineResult) -> str:
    """The conditions under which the certificate of section 2 holds, by the bound used."""
    if result.design.bound_method == "layer":
        return "without voltage saturation and from a start on the reference"
    return "at any voltage within the limit and velocities within the envelope"


def _certificate_note(bound_method: str) -> str:
    """What the certificate says about the runs below, for the bound ``delta`` was taken by."""
    if bound_method == "layer":
        return (
            "delta is the boundary-layer bound (the voltage bound's velocity fixed point "
            "diverged), so the certificate |s| <= Phi of section 2 assumes no voltage "
            "saturation and a start on the reference. These runs start off the reference "
            "and saturate the drives for the first tens of milliseconds, so it does not "
            "apply to them as such; the last rows of each table show how far the ISMC's s "
            "actually went (1 = the layer's edge)."
        )
    return (
        "delta bounds the perturbation over the whole voltage range, so the certificate "
        "|s| <= Phi of section 2 covers saturated samples too, for velocities within the "
        "envelope of section 2 and from s(0) = 0; whether the error then stays within "
        "||h||_1 Phi while the drives saturate is a separate question (the anti-windup "
        "changes the integral that s measures). The last rows of each table show how far "
        "the ISMC's s actually went (1 = the layer's edge)."
    )


def _simulation_section(result: PipelineResult) -> list[str]:
    lines = [
        "## 3. Simulation of the paper's scenarios",
        "",
        f"The paper's initial poses, robot at rest at t = 0, the robot's "
        f"{result.robot.voltage_limit:g} V limit. The nominal plant "
        "is the robot above; the perturbed plant is the weakest corner of the uncertainty "
        "box with its largest constant load (`omni_toolbox.app.pipeline.perturbed_plant`). "
        "Figures in the layout of the paper's Figs. 4-7: PID dashed, ISMC solid.",
        "",
        _certificate_note(result.design.bound_method),
        "",
    ]
    for case in result.cases:
        lines += [
            f"### {case.scenario}, {case.plant} plant, {case.sensing} sensing",
            "",
            f"![{case.scenario} {case.plant} {case.sensing}]({case.figure.name})",
            "",
            f"Samples: `{case.csv.name}`.",
            "",
            *_metrics_table(case),
        ]
    return lines


_ADVANTAGE_METRICS = (
    ("overshoot", "overshoot"),
    ("settling time", "settling_time"),
    ("steady error", "steady_state_error"),
    ("IAE", "iae"),
)


def _metric(case: SimulationCase, name: str) -> dict[str, Sequence[float]]:
    if name == "overshoot":
        return dict(case.overshoot)
    return {label: getattr(m, name) for label, m in case.metrics.items()}


def _share(values: dict[str, Sequence[float]], axis: int) -> str:
    share = advantage_from_gains(values, axis)
    if share is not None:
        return f"{100 * share:.0f} %"
    pid, ismc, equivalent = (values[k][axis] for k in ("pid", "ismc", "pid_equivalent"))
    if not all(math.isfinite(v) for v in (pid, ismc, equivalent)):
        return "n/a (a run never settles)"
    if max(abs(pid), abs(ismc)) < NUMERICAL_ZERO:
        return "n/a (both at numerical zero)"
    return f"ISMC not better ({ismc:.3g} vs PID {pid:.3g})"


def _advantage_section(result: PipelineResult) -> list[str]:
    lines = [
        "## 4. How much of ISMC's advantage comes from its equivalent gains",
        "",
        "Inside its boundary layer the ISMC is a linear PID with gains K_p + rho K_d/Phi, "
        "rho K_p/Phi and K_d + rho/Phi (section 2), far above the tuned PID's, which has "
        "the bandwidth of ISMC's PD part. A PID with exactly the equivalent gains was "
        "simulated too (ideal sensing). It is not the ISMC itself: it starts its integral "
        "at 0 where the ISMC stores its initial error terms (s(0) = 0), and its anti-windup "
        "gain is sqrt(K_i K_d) where the ISMC's is K_p, which matters while the drives "
        "saturate at the start. Each cell is (m_PID - m_equivalent) / (m_PID - m_ISMC) for "
        "that metric: 100 % means the equivalent gains alone explain all of ISMC's "
        f"improvement over the tuned PID, above 100 % that the equivalent PID does even "
        f"better than ISMC. A share is given only where ISMC beats the tuned PID by at "
        f"least {100 * MATERIAL_IMPROVEMENT:.0f} %.",
        "",
    ]
    rows = []
    shares: dict[str, list[float]] = {title: [] for title, _ in _ADVANTAGE_METRICS}
    not_better: dict[str, int] = {title: 0 for title, _ in _ADVANTAGE_METRICS}
    for case in result.cases:
        if "pid_equivalent" not in case.metrics:
            continue
        for title, name in _ADVANTAGE_METRICS:
            values = _metric(case, name)
            rows.append(
                [f"{case.scenario}, {case.plant}", title, *(_share(values, i) for i in range(3))]
            )
            for i in range(3):
                share = advantage_from_gains(values, i)
                if share is not None:
                    shares[title].append(share)
                elif _share(values, i).startswith("ISMC not better"):
                    not_better[title] += 1
    lines += _table(["scenario, plant", "metric", *AXES], rows)
    summary_rows = [
        [
            title,
            len(shares[title]),
            "n/a" if not shares[title] else f"{100 * statistics.median(shares[title]):.0f} %",
            not_better[title],
        ]
        for title, _ in _ADVANTAGE_METRICS
    ]
    lines += _table(
        ["metric", "cells where ISMC is better", "median share", "cells where ISMC is not better"],
        summary_rows,
    )
    pooled = [v for values in shares.values() for v in values]
    median = statistics.median(pooled) if pooled else math.nan
    if not pooled:
        verdict = "ISMC did not beat the tuned PID by a material margin in any cell."
    elif median >= 0.5:
        verdict = (
            f"In plain words: where ISMC beats the tuned PID, a PID with ISMC's equivalent "
            f"gains gets a median {100 * median:.0f} % of that improvement (per metric in the "
            "table above). Most of ISMC's advantage in this comparison therefore comes from "
            "its high equivalent gains inside the boundary layer, not from the sliding mode "
            "as such. What the integral sliding surface adds is the certificate of section "
            f"2: for every plant in the uncertainty box, {_certificate_scope(result)}, "
            "|s| <= Phi bounds the error by ||h||_1 Phi; a PID with the "
            "same gains has no such certificate. The price of the high gains shows with "
            "encoder sensing: quantisation noise is amplified (the chattering rows of "
            "section 3)."
        )
    else:
        verdict = (
            f"In plain words: where ISMC beats the tuned PID, a PID with ISMC's equivalent "
            f"gains gets a median of only {100 * median:.0f} % of that improvement: here most "
            "of the advantage comes from the sliding surface, not from the equivalent gains."
        )
    return [*lines, verdict, ""]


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
    return ["## Stage times", "", *_table(["stage", "s"], rows)]


def write_report(result: PipelineResult, path: Path) -> Path:
    """Write ``report.md`` for ``result`` to ``path`` and return the path."""
    lines = [
        "# omni-toolbox design report",
        "",
        "Integral sliding mode control (Kao, Chiou and Ho, ASCC 2011) designed for one "
        "robot by `omni-toolbox design`. Everything here was computed by that command; "
        f"overall result: {'all checks passed' if result.passed else 'SOME CHECKS FAILED'}.",
        "",
        *_robot_section(result),
        *_derivation_section(result),
        *_design_section(result),
        *_simulation_section(result),
        *_advantage_section(result),
        *_export_section(result),
        *_timing_section(result),
    ]
    path.write_text("\n".join(lines))
    return path
