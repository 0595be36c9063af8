"""``report.md`` of ``omni-toolbox design``: gains, margins, bounds, metrics and figures.

The report is plain Markdown with the figures embedded by relative path, so it
reads the same in a browser, an editor or a repository viewer. Its numbers come
from the :class:`~omni_toolbox.pipeline.PipelineResult`; nothing is recomputed here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omni_toolbox.conventions import AXES

if TYPE_CHECKING:
    from omni_toolbox.pipeline import PipelineResult, SimulationCase

__all__ = ["advantage_from_gains", "write_report"]

_LABELS = {"pid": "PID (tuned)", "ismc": "ISMC", "pid_equivalent": "PID (ISMC-equivalent gains)"}


def _fmt(value: Any) -> str:
    if value is None:
        return "inf"
    if isinstance(value, list | tuple):
        if len(value) == 2 and all(isinstance(v, float | int) for v in value):
            re, im = value
            return f"{re:.4g}" if im == 0 else f"{re:.4g} {'+' if im > 0 else '-'} {abs(im):.4g}j"
        return ", ".join(_fmt(v) for v in value)
    if isinstance(value, float):
        return "inf" if math.isinf(value) else f"{value:.4g}"
    return str(value)


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(cell) for cell in row) + " |" for row in rows]
    return [*lines, ""]


def advantage_from_gains(values: dict[str, Sequence[float]], axis: int) -> float | None:
    """Share of ISMC's improvement over the tuned PID that the equivalent PID also gets.

    ``values`` maps ``"pid"``, ``"ismc"`` and ``"pid_equivalent"`` to one metric
    per axis (lower is better). The share is ``(m_pid - m_equivalent) /
    (m_pid - m_ismc)`` on ``axis``; None when ISMC does not improve on the PID
    there (the share is then meaningless).
    """
    pid, ismc, equivalent = (values[k][axis] for k in ("pid", "ismc", "pid_equivalent"))
    gain = pid - ismc
    if not gain > 1e-9 * max(abs(pid), 1e-300):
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
    ("delta (eq. (51))", "delta"),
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
    rows = [(label, *data[key]) for label, key in _GAIN_ROWS]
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
        f"Sample time T_s = {data['sample_time']:g} s; spec: {_fmt(data['spec'])}; "
        f"uncertainty box: {_fmt(data['uncertainty'])}.",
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
    return _table(["metric (m, rad)", *(_LABELS.get(k, k) for k in labels)], rows)


def _simulation_section(result: PipelineResult) -> list[str]:
    lines = [
        "## 3. Simulation of the paper's scenarios",
        "",
        "The paper's initial poses, robot at rest at t = 0, 24 V limit. The nominal plant "
        "is the robot above; the perturbed plant is the weakest corner of the uncertainty "
        "box with its largest constant load (`omni_toolbox.pipeline.perturbed_plant`). "
        "Figures in the layout of the paper's Figs. 4-7: PID dashed, ISMC solid.",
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
    if share is None:
        return f"no gain ({values['ismc'][axis]:.3g} vs PID {values['pid'][axis]:.3g})"
    return f"{100 * share:.0f} %"


def _advantage_section(result: PipelineResult) -> list[str]:
    lines = [
        "## 4. How much of ISMC's advantage comes from its equivalent gains",
        "",
        "Inside its boundary layer the ISMC is a linear PID with gains K_p + rho K_d/Phi, "
        "rho K_p/Phi and K_d + rho/Phi (section 2), far above the tuned PID's, which has "
        "the bandwidth of ISMC's PD part. A PID with exactly the equivalent gains was "
        "simulated too (ideal sensing). Each cell is (m_PID - m_equivalent) / (m_PID - "
        "m_ISMC) for that metric: 100 % means the equivalent gains alone explain all of "
        "ISMC's improvement over the tuned PID, above 100 % that the equivalent PID does "
        "even better than ISMC; 'no gain' means ISMC did not improve on the tuned PID.",
        "",
    ]
    rows = []
    shares: list[float] = []
    no_gain = 0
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
                if share is None:
                    no_gain += 1
                else:
                    shares.append(share)
    lines += _table(["scenario, plant", "metric", *AXES], rows)
    if shares:
        ordered = sorted(shares)
        median = ordered[len(ordered) // 2]
        lines += [
            f"In plain words: over the {len(shares)} cells where ISMC beats the tuned PID, "
            f"the ISMC-equivalent PID gets a median {100 * median:.0f} % of that improvement "
            f"(range {100 * ordered[0]:.0f} % to {100 * ordered[-1]:.0f} %); in {no_gain} "
            "cells ISMC is not better than the tuned PID at all. Most of ISMC's advantage "
            "in this comparison therefore comes from its high equivalent gains inside the "
            "boundary layer, not from the sliding mode as such. What the integral sliding "
            "surface adds is the guarantee: with s(0) = 0 the error follows the nominal PD "
            "response from t = 0, and |s| <= Phi bounds the error for every plant in the "
            "box (section 2), where a PID with the same gains has no such certificate. "
            "The price of the high gains shows with encoder sensing: quantisation noise "
            "is amplified (the chattering rows of section 3)."
            if median >= 0.5
            else f"In plain words: over the {len(shares)} cells where ISMC beats the tuned "
            f"PID, the ISMC-equivalent PID gets a median of only {100 * median:.0f} % of "
            f"that improvement; in {no_gain} cells ISMC is not better. Here most of the "
            "advantage comes from the sliding surface, not from the equivalent gains.",
            "",
        ]
    else:
        lines += ["ISMC did not improve on the tuned PID in any cell.", ""]
    return lines


def _export_section(result: PipelineResult) -> list[str]:
    lines = [
        "## 5. Generated C",
        "",
        "In `c/ismc/` and `c/pid/`: the CasADi-generated laws with their C API, a Makefile "
        "and a CMakeLists.txt each, verified against the Python controllers:",
        "",
    ]
    for report in result.exports:
        lines += ["```", report.format().rstrip(), "```", ""]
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
