"""Section 3 of ``report.md``: the simulations of one design, case by case, with metrics.

:func:`simulation_section` writes the cases of the report's design (started as it was
designed, :mod:`design.start`); :func:`paper_section` the paper's own design from its
step start, when ``design`` chose another (:mod:`omni_toolbox.app.selection`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from omni_toolbox import controllers
from omni_toolbox.app.comparison import NUMERICAL_ZERO
from omni_toolbox.app.markdown import fmt, table
from omni_toolbox.app.report_choice import paper_result, start_text
from omni_toolbox.app.report_sections import certificate_lines
from omni_toolbox.app.results import ISMC_RUN, RUN_LABELS
from omni_toolbox.conventions import AXES

if TYPE_CHECKING:
    from omni_toolbox.app.results import PipelineResult, SimulationCase

__all__ = ["ROBOT_UNITS", "paper_section", "simulation_section"]

_AXIS_UNITS = ("m", "m", "rad")
ROBOT_UNITS = {
    "mass": "kg",
    "inertia": "kg m^2",
    "body_radius": "m",
    "wheel_radius": "m",
    "torque_constant": "N m/A",
    "armature_resistance": "ohm",
    "gear_ratio": "",
    "back_emf_constant": "V s/rad",
    "wheel_angles": "rad",
    "voltage_limit": "V",
    "encoder_ppr": "pulses/rev",
}
"""The unit of each robot field, as the report prints it."""


def _metric_cell(value: float) -> str:
    """A metric value; below :data:`NUMERICAL_ZERO` it is the integration floor, not a number."""
    if math.isfinite(value) and abs(value) < NUMERICAL_ZERO:
        return f"~0 (< {NUMERICAL_ZERO:.0e})"
    return fmt(value)


_ERROR_ROWS: tuple[tuple[str, str, tuple[str, str, str]], ...] = (
    ("IAE", "iae", ("m s", "m s", "rad s")),
    ("RMS error", "rms", _AXIS_UNITS),
    ("steady error (max over the last 1 s)", "steady_state_error", _AXIS_UNITS),
    ("settling time (1 mm, 0.1 deg band)", "settling_time", ("s", "s", "s")),
)
_VOLTAGE_ROWS = (
    ("effort", "effort", "V^2 s"),
    ("chattering (total variation of U_C)", "chattering", "V"),
    ("peak voltage", "peak_voltage", "V"),
    ("time in saturation", "saturation_time", "s"),
)


def _metrics_table(case: SimulationCase) -> list[str]:
    labels = list(case.metrics)
    rows: list[list[Any]] = []
    for i, axis in enumerate(AXES):
        rows.append(
            [f"initial error abs(e(0)), {axis} [{_AXIS_UNITS[i]}]"]
            + [case.initial_error[i]] * len(labels)
        )
    for i, axis in enumerate(AXES):
        title = f"peak abs(e) after t = {case.transient_end[i]:.3g} s, {axis} [{_AXIS_UNITS[i]}]"
        rows.append([title, *(_metric_cell(case.peak_after_transient[k][i]) for k in labels)])
    for title, name, units in _ERROR_ROWS:
        for i, axis in enumerate(AXES):
            cells = [_metric_cell(getattr(case.metrics[k], name)[i]) for k in labels]
            rows.append([f"{title}, {axis} [{units[i]}]", *cells])
    for i, axis in enumerate(AXES):
        cells = [_metric_cell(case.overshoot[k][i]) for k in labels]
        rows.append([f"overshoot past zero, {axis} [{_AXIS_UNITS[i]}]", *cells])
    for title, name, unit in _VOLTAGE_ROWS:
        rows.append([f"{title} [{unit}]", *(getattr(case.metrics[k], name) for k in labels)])
    for i, axis in enumerate(AXES):
        ratios: list[Any] = [_s_over_phi(case, k, i) for k in labels]
        rows.append([f"max abs(s)/Phi, {axis} [1]", *ratios])
    return table(["metric", *(RUN_LABELS.get(k, k) for k in labels)], rows)


def _s_over_phi(case: SimulationCase, run: str, axis: int) -> Any:
    """The ISMC's ``max |s| / Phi``; the other runs have no ``s`` or no ``Phi``."""
    if run == ISMC_RUN:
        return case.s_over_phi[axis]
    info = controllers.controller(case.runs[run].controller)
    return "n/a (no Phi)" if info.sliding else "n/a (no s)"


def _plant_lines(result: PipelineResult) -> list[str]:
    """The perturbed plant's parameters and load, and the encoder runs' sensing."""
    lines: list[str] = []
    if result.perturbed is not None:
        nominal, weak = result.robot.to_dict(), result.perturbed.robot.to_dict()
        rows = []
        for name in (
            "mass",
            "inertia",
            "torque_constant",
            "back_emf_constant",
            "armature_resistance",
            "wheel_radius",
        ):
            change = 100.0 * (weak[name] / nominal[name] - 1.0)
            rows.append(
                (
                    name,
                    f"{nominal[name]:.4g}",
                    f"{weak[name]:.4g}",
                    f"{change:+.1f} %",
                    ROBOT_UNITS[name],
                )
            )
        fx, fy, torque = result.perturbed.load
        lines += [
            "The perturbed plant is the weakest corner of the uncertainty box (every parameter "
            "at the end of its range that lowers the acceleration per volt; "
            "`omni_toolbox.app.pipeline.perturbed_case`); the controllers still use the "
            "nominal robot:",
            "",
            *table(["parameter", "nominal", "perturbed plant", "change", "unit"], rows),
            f"It also carries a constant world-frame load F_x = {fx:g} N, F_y = {fy:g} N, "
            f"M = {torque:g} N m (the box's largest force, along x, and its largest torque).",
            "",
        ]
    if result.encoder is not None:
        robot = result.robot
        counts = robot.counts_per_wheel_turn
        rim = 2.0 * math.pi * robot.wheel_radius / counts
        sample_time = result.gains.sample_time
        pole = math.exp(-2.0 * math.pi * result.encoder.cutoff_hz * sample_time)
        estimator = (
            f"a model-based observer (the nominal eq. (9) driven by the applied voltages, "
            f"corrected by the odometry pose; both error poles at z = {pole:.4f}, a "
            f"{result.encoder.cutoff_hz:g} Hz bandwidth)"
            if result.encoder.velocity == "observer"
            else f"the pose difference through a {result.encoder.cutoff_hz:g} Hz first-order "
            "low-pass filter"
        )
        lines += [
            f"Encoder sensing: {robot.encoder_ppr} pulses/rev with x4 decoding, {counts} counts "
            f"per wheel turn ({1e6 * rim:.1f} um at the rim); the pose from wheel odometry with "
            f"the nominal R_w and L; the velocity from {estimator} "
            "(`omni_toolbox.sensing.EncoderSensing`).",
            "",
        ]
    return lines


def simulation_section(
    result: PipelineResult, title: str = "## 3. Simulation of the paper's scenarios"
) -> list[str]:
    transient = result.cases[0].transient_end if result.cases else (math.nan,) * 3
    design = result.design
    lines = [
        title,
        "",
        f"Gains of this report's design ({_bandwidth(design.gains.spec)}), every run "
        f"{start_text(design.start, design.join_times)}.",
        "",
        f"The paper's initial poses, robot at rest at t = 0, the robot's "
        f"{result.robot.voltage_limit:g} V limit on every wheel. Three controllers: the tuned "
        "PID (dashed), the ISMC (solid) and a PID with the ISMC's equivalent gains "
        "(dotted, section 4). The first figure of each case is in the layout of the paper's "
        "Figs. 4-7; the second shows the wheel voltages of each run and the ISMC's s / Phi "
        "per axis, as log |s| / Phi (the certificate is |s| <= Phi: below the dashed line "
        "at 1). Each CSV holds all three runs; its `controller` column is `pid`, `ismc` "
        "and `pid_equivalent` (the PID with the ISMC's equivalent gains).",
        "",
        *_plant_lines(result),
        f"The initial error is the scenario's initial pose against the reference, the same for "
        f'every run. "After the transient" means from the PD design\'s 2 % settling time on '
        f"({', '.join(f'{t:.3g} s' for t in transient)} for x, y, theta). Values below "
        f"{NUMERICAL_ZERO:.0e} (m, rad) are the integration floor and are printed as ~0.",
        "",
        *certificate_lines(result, where="simulation"),
    ]
    for case in result.cases:
        shaped = ", shaped start" if case.start == "shaped" else ""
        lines += [
            f"### {case.scenario}, {case.plant} plant, {case.sensing} sensing{shaped}",
            "",
            f"![{case.scenario} {case.plant} {case.sensing}]({case.figure.name})",
            "",
            f"![{case.scenario} {case.plant} {case.sensing}: voltages and s]"
            f"({case.signals_figure.name})",
            "",
            f"Samples of the tuned PID and the ISMC: `{case.csv.name}`.",
            "",
            *_metrics_table(case),
        ]
    return lines


def _bandwidth(spec: Mapping[str, Any]) -> str:
    """The spec's form and speed in words (``omega_n = 10 rad/s, zeta = 1``)."""
    keys = [k for k in ("omega_n", "zeta", "settling_time", "overshoot") if k in spec]
    return ", ".join(f"{k} = {fmt(spec[k])}" for k in keys) or str(spec.get("method", "given"))


def paper_section(result: PipelineResult) -> list[str]:
    """Section 3b: the paper's design from its step start, when ``design`` chose another."""
    paper = paper_result(result)
    if paper is None:
        return []
    return simulation_section(
        paper, "## 3b. The paper's design from its step start (reproduction, not certified)"
    )
