"""The simulate stage of ``omni-toolbox design``: every case of one design, its files and metrics.

Per paper scenario (started as the design starts it, :mod:`design.start`), three variants
(:data:`VARIANTS`): ideal and encoder sensing on the nominal plant, ideal sensing on the
perturbed plant; per variant the tuned PID, the ISMC and the PID with the ISMC's
equivalent gains, two figures and a CSV (:func:`planned_outputs` names them).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omni_toolbox import controllers
from omni_toolbox.app.manifest import OutputFolder
from omni_toolbox.app.results import (
    EQUIVALENT_PID,
    ISMC_RUN,
    RUN_LABELS,
    RUN_STYLES,
    STA_RUN,
    TUNED_PID,
    PerturbedPlant,
    SimulationCase,
)
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

if TYPE_CHECKING:
    from design.tune import Design
    from omni_toolbox.scenarios import Scenario
    from omni_toolbox.sensing import EncoderSensing
    from omni_toolbox.simulate import Results

__all__ = [
    "PAPER_PREFIX",
    "SCENARIO_NAMES",
    "VARIANTS",
    "case_files",
    "equivalent_pid_gains",
    "overshoot",
    "peak_after",
    "simulate_stage",
]

SCENARIO_NAMES = ("line", "circle")


def equivalent_pid_gains(gains: Gains) -> Gains:
    """``gains`` with the PID gains replaced by the ISMC's boundary-layer equivalents."""
    axes = []
    for axis in gains.axes:
        kp, ki, kd = axis.equivalent_pid
        axes.append(dataclasses.replace(axis, kp_pid=kp, ki_pid=ki, kd_pid=kd))
    return dataclasses.replace(gains, axes=tuple(axes))  # type: ignore[arg-type]


def overshoot(run: Results) -> tuple[float, float, float]:
    """Largest swing of the error past zero, against the sign of the initial error, per axis.

    0 for an error that decays without crossing zero (the nominal PD response
    at ``zeta = 1``); a PID integrating the initial error overshoots.
    """
    import numpy as np

    sign = np.sign(run.error[0])
    swing = np.max(np.maximum(-sign * run.error, 0.0), axis=0)
    return float(swing[0]), float(swing[1]), float(swing[2])


def peak_after(run: Results, start: Sequence[float]) -> tuple[float, float, float]:
    """``max |e|`` per axis over the samples with ``t >= start[axis]`` (m, m, rad).

    The peak error once the transient from the initial offset is over; NaN for
    an axis whose window holds no sample.
    """
    from omni_toolbox.metrics import peak_after as peaks_of

    peaks = peaks_of(run.t, run.error, start)
    return float(peaks[0]), float(peaks[1]), float(peaks[2])


VARIANTS = (("ideal", "nominal"), ("encoder", "nominal"), ("ideal", "perturbed"))
"""Sensing and plant of the simulated cases, per scenario (module docstring)."""


def _stem(scenario: str, sensing: str, plant: str, prefix: str = "") -> str:
    return f"{prefix}{scenario}_{sensing}" + ("" if plant == "nominal" else "_perturbed")


PAPER_PREFIX = "paper_"
"""File prefix of the paper-reproduction runs (the paper's design from its step start)."""


def case_files(automatic: bool = False) -> list[str]:
    """The files of :func:`simulate_stage`, relative to the output folder.

    ``automatic``: the design was chosen (:mod:`omni_toolbox.app.selection`), so the
    paper-reproduction runs are written too, prefixed :data:`PAPER_PREFIX`.
    """
    names: list[str] = []
    for prefix in ("", PAPER_PREFIX) if automatic else ("",):
        for scenario_name in SCENARIO_NAMES:
            for sensing, plant in VARIANTS:
                stem = _stem(scenario_name, sensing, plant, prefix)
                names += [f"{stem}.png", f"{stem}_signals.png", f"{stem}.csv"]
    return names


def _started(robot: RobotParams, design: Design, name: str) -> Scenario:
    """Scenario ``name`` as ``design`` starts it: the paper's step, or its shaped start.

    The join time is the design's own for a design scenario of that name, else the one
    :func:`design.start.join_time` chooses.
    """
    from design.start import join_time, shaped_scenario
    from omni_toolbox.scenarios import scenario

    case = scenario(name)
    if design.start != "shaped":
        return case
    joins = dict(zip(design.scenarios, design.join_times, strict=False))
    return shaped_scenario(case, joins.get(name) or join_time(robot, case))


def simulate_stage(
    robot: RobotParams,
    design: Design,
    perturbed: PerturbedPlant,
    encoder: EncoderSensing,
    folder: OutputFolder,
    prefix: str = "",
) -> list[SimulationCase]:
    import numpy as np

    from omni_toolbox.disturbances import ConstantLoad
    from omni_toolbox.metrics import compute_metrics
    from omni_toolbox.sensing import IdealSensing, Sensing
    from omni_toolbox.simulate import simulate

    gains = design.gains
    phi = gains.column("phi")
    transient_end = tuple(float(axis.transient.settling_time) for axis in design.axes)
    equivalent = equivalent_pid_gains(gains)
    fx, fy, torque = perturbed.load
    load = [ConstantLoad(fx=fx, fy=fy, m=torque)]
    variants: tuple[tuple[str, str, Sensing, RobotParams, list[ConstantLoad]], ...] = (
        ("ideal", "nominal", IdealSensing(), robot, []),
        ("encoder", "nominal", encoder, robot, []),
        ("ideal", "perturbed", IdealSensing(), perturbed.robot, load),
    )
    cases = []
    for name in SCENARIO_NAMES:
        case = _started(robot, design, name)
        for sensing_name, plant_name, sensing, plant, loads in variants:
            options: dict[str, Any] = {
                "robot": robot,
                "plant_robot": plant,
                "sensing": sensing,
                "disturbances": loads,
            }
            runs = {
                TUNED_PID: simulate(controllers.BASELINE.name, case, gains=gains, **options),
                ISMC_RUN: simulate(controllers.ISMC.name, case, gains=gains, **options),
                EQUIVALENT_PID: simulate(
                    controllers.BASELINE.name, case, gains=equivalent, **options
                ),
                STA_RUN: simulate(controllers.STA.name, case, gains=gains, **options),
            }
            metrics = {
                label: compute_metrics(r.t, r.error, r.voltage, r.voltage_limit)
                for label, r in runs.items()
            }
            first = np.abs(runs[ISMC_RUN].error[0])
            peak = np.max(np.abs(runs[ISMC_RUN].s), axis=0) / np.asarray(phi)
            stem = _stem(name, sensing_name, plant_name, prefix)
            title = f"{name}, {plant_name} plant, {sensing_name} sensing" + (
                ", shaped start" if design.start == "shaped" else ""
            )
            ordered = [runs[k] for k in RUN_LABELS]
            folder.write(
                {
                    f"{stem}.png": functools.partial(_plot, ordered, title=title),
                    f"{stem}_signals.png": functools.partial(
                        _plot_signals, ordered, title=title, phi=phi
                    ),
                    f"{stem}.csv": functools.partial(
                        _csv,
                        [
                            # The equivalent PID is a PID too: the CSV names it apart.
                            dataclasses.replace(run, controller=name)
                            for name, run in runs.items()
                        ],
                    ),
                }
            )
            figure, signals = folder.target(f"{stem}.png"), folder.target(f"{stem}_signals.png")
            csv = folder.target(f"{stem}.csv")
            cases.append(
                SimulationCase(
                    scenario=name,
                    sensing=sensing_name,
                    plant=plant_name,
                    runs=runs,
                    metrics=metrics,
                    overshoot={label: overshoot(r) for label, r in runs.items()},
                    initial_error=(float(first[0]), float(first[1]), float(first[2])),
                    transient_end=(transient_end[0], transient_end[1], transient_end[2]),
                    peak_after_transient={
                        label: peak_after(r, transient_end) for label, r in runs.items()
                    },
                    s_over_phi=(float(peak[0]), float(peak[1]), float(peak[2])),
                    figure=figure,
                    signals_figure=signals,
                    csv=csv,
                    start=design.start,
                )
            )
    return cases


def _plot(runs: list[Results], path: Path, *, title: str) -> None:
    from omni_toolbox.plotting import plot_tracking

    plot_tracking(
        runs,
        path,
        title=title,
        labels=list(RUN_LABELS.values()),
        styles=list(RUN_STYLES.values()),
    )


def _plot_signals(runs: list[Results], path: Path, *, title: str, phi: Sequence[float]) -> None:
    from omni_toolbox.plotting import plot_signals

    plot_signals(
        runs,
        path,
        phi=phi,
        title=title,
        labels=list(RUN_LABELS.values()),
        styles=list(RUN_STYLES.values()),
    )


def _csv(runs: list[Results], path: Path) -> None:
    from omni_toolbox.simulate import write_csv

    write_csv(runs, path)
