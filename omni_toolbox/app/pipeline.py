"""The whole design pipeline behind ``omni-toolbox design``, one stage after another.

1. **derive**: derive eqs. (1)-(9) and the ISMC law symbolically and check them
   against the numeric model (:mod:`derivation`);
2. **tune**: PD, PID and switching gains with python-control, and their
   certificate (:mod:`design`); a design whose drives saturate is carried on
   marked not certified (``allow_saturation``), not refused;
3. **simulate**: both paper scenarios, the tuned PID, the ISMC and the
   *equivalent PID* of the ISMC's boundary layer (below): with ideal and with
   encoder sensing (velocity from the model-based observer) on the nominal
   plant, and with ideal sensing on a *perturbed* plant (the weakest corner
   of the uncertainty box: every parameter at the end of its range that
   lowers the traction, and the box's largest constant load,
   :func:`perturbed_case`). The robot's voltage limit applies throughout.
   Each case gets two figures: the paper's layout (paths and errors) and the
   wheel voltages with ``s / Phi`` (:mod:`omni_toolbox.plotting`);
4. **export**: C code of the ISMC and PID laws, compiled and verified against
   Python in double and in single precision (:mod:`omni_toolbox.codegen`);
5. **report**: ``report.md`` with the tables and figures (:mod:`omni_toolbox.app.report`).

Where the ISMC's advantage comes from
-------------------------------------
Inside its boundary layer the ISMC is a linear PID with gains
``K_p + rho K_d / Phi``, ``rho K_p / Phi`` and ``K_d + rho / Phi``
(``AxisGains.equivalent_pid``), far higher than the tuned PID's. The pipeline
therefore also runs a PID with exactly those gains; that PID against the tuned
one shows what the high gains alone buy. It is not the ISMC itself (its
integral starts at 0 rather than at the stored initial error terms, and its
anti-windup gain differs), so ISMC against it bounds, rather than isolates,
what the integral sliding surface adds. The report states both.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from omni_toolbox.app.manifest import OutputFolder, export_file_names
from omni_toolbox.app.results import PerturbedPlant, PipelineResult, SimulationCase
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import WEAKEST_SIGNS, UncertaintySpec

if TYPE_CHECKING:
    from derivation.checks import CheckReport
    from design.specs import PDSpec
    from design.tune import Design
    from omni_toolbox.scenarios import Scenario
    from omni_toolbox.sensing import EncoderSensing
    from omni_toolbox.simulate import Results

__all__ = [
    "STAGES",
    "PerturbedPlant",
    "PipelineResult",
    "SimulationCase",
    "equivalent_pid_gains",
    "overshoot",
    "peak_after",
    "perturbed_case",
    "perturbed_plant",
    "planned_outputs",
    "run_pipeline",
]

STAGES = ("derive", "tune", "simulate", "export", "report")
"""The stages, in order; ``progress`` is called with each name as it starts."""

SCENARIO_NAMES = ("line", "circle")


def equivalent_pid_gains(gains: Gains) -> Gains:
    """``gains`` with the PID gains replaced by the ISMC's boundary-layer equivalents."""
    axes = []
    for axis in gains.axes:
        kp, ki, kd = axis.equivalent_pid
        axes.append(dataclasses.replace(axis, kp_pid=kp, ki_pid=ki, kd_pid=kd))
    return dataclasses.replace(gains, axes=tuple(axes))  # type: ignore[arg-type]


def _derive_stage(robot: RobotParams) -> CheckReport:
    from derivation.checks import run_checks

    return run_checks(wheel_angles=robot.wheel_angles)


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
    import numpy as np

    peaks = []
    for axis in range(3):
        window = np.abs(run.error[run.t >= start[axis], axis])
        peaks.append(float(np.max(window)) if window.size else math.nan)
    return peaks[0], peaks[1], peaks[2]


def perturbed_plant(robot: RobotParams, uncertainty: UncertaintySpec) -> RobotParams:
    """The weakest corner of the box: heavier, weaker motors, more resistance, bigger wheels.

    Every parameter at the end of its range that lowers the traction
    (:data:`omni_toolbox.uncertainty.WEAKEST_SIGNS`), built by
    :meth:`~omni_toolbox.uncertainty.UncertaintySpec.perturb`, so ``K_b``
    moves with ``K_t`` by the same factor.
    """
    return uncertainty.perturb(robot, WEAKEST_SIGNS)


def perturbed_case(robot: RobotParams, uncertainty: UncertaintySpec) -> PerturbedPlant:
    """The plant of the perturbed cases: :func:`perturbed_plant` and the box's largest loads.

    The load is constant in the world frame: the box's whole force on x
    (``F_x = force``, ``F_y = 0``) and its whole torque.
    """
    load = (float(uncertainty.force), 0.0, float(uncertainty.torque))
    return PerturbedPlant(perturbed_plant(robot, uncertainty), load)


_VARIANTS = (("ideal", "nominal"), ("encoder", "nominal"), ("ideal", "perturbed"))
"""Sensing and plant of the simulated cases, per scenario (module docstring)."""
EXPORT_KINDS: tuple[Literal["ismc"], Literal["pid"]] = ("ismc", "pid")


def _stem(scenario: str, sensing: str, plant: str, prefix: str = "") -> str:
    return f"{prefix}{scenario}_{sensing}" + ("" if plant == "nominal" else "_perturbed")


PAPER_PREFIX = "paper_"
"""File prefix of the paper-reproduction runs (the paper's design from its step start)."""


def planned_outputs(automatic: bool = False) -> tuple[str, ...]:
    """Every file the pipeline writes, relative to its output folder (``app.outputs``).

    ``automatic``: the design was chosen (:mod:`omni_toolbox.app.selection`), so the
    paper-reproduction runs are written too, prefixed :data:`PAPER_PREFIX`.
    """
    names = ["gains.toml", "report.md"]
    for prefix in ("", PAPER_PREFIX) if automatic else ("",):
        for scenario_name in SCENARIO_NAMES:
            for sensing, plant in _VARIANTS:
                stem = _stem(scenario_name, sensing, plant, prefix)
                names += [f"{stem}.png", f"{stem}_signals.png", f"{stem}.csv"]
    for kind in EXPORT_KINDS:
        names += [f"c/{kind}/{name}" for name in export_file_names("omni", kind)]
    return tuple(names)


_RUN_LABELS = {"pid": "PID (tuned)", "ismc": "ISMC", "pid_equivalent": "PID (ISMC-equivalent)"}
_RUN_STYLES = {"pid": "--", "ismc": "-", "pid_equivalent": ":"}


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


def _simulate_stage(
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
            runs = {kind: simulate(kind, case, gains=gains, **options) for kind in ("pid", "ismc")}
            runs["pid_equivalent"] = simulate("pid", case, gains=equivalent, **options)
            metrics = {
                label: compute_metrics(r.t, r.error, r.voltage, r.voltage_limit)
                for label, r in runs.items()
            }
            first = np.abs(runs["ismc"].error[0])
            peak = np.max(np.abs(runs["ismc"].s), axis=0) / np.asarray(phi)
            stem = _stem(name, sensing_name, plant_name, prefix)
            title = f"{name}, {plant_name} plant, {sensing_name} sensing" + (
                ", shaped start" if design.start == "shaped" else ""
            )
            ordered = [runs[k] for k in _RUN_LABELS]
            folder.write(
                {
                    f"{stem}.png": functools.partial(_plot, ordered, title=title),
                    f"{stem}_signals.png": functools.partial(
                        _plot_signals, ordered, title=title, phi=phi
                    ),
                    f"{stem}.csv": functools.partial(
                        _csv,
                        [
                            runs["pid"],
                            runs["ismc"],
                            # A PID too, so the CSV names it apart from the tuned one.
                            dataclasses.replace(
                                runs["pid_equivalent"], controller="pid_equivalent"
                            ),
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
        labels=list(_RUN_LABELS.values()),
        styles=list(_RUN_STYLES.values()),
    )


def _plot_signals(runs: list[Results], path: Path, *, title: str, phi: Sequence[float]) -> None:
    from omni_toolbox.plotting import plot_signals

    plot_signals(
        runs,
        path,
        phi=phi,
        title=title,
        labels=list(_RUN_LABELS.values()),
        styles=list(_RUN_STYLES.values()),
    )


def _csv(runs: list[Results], path: Path) -> None:
    from omni_toolbox.simulate import write_csv

    write_csv(runs, path)


def _export_stage(robot: RobotParams, gains: Gains, folder: OutputFolder) -> list[Any]:
    from omni_toolbox.codegen import export_controller
    from omni_toolbox.codegen.verify import verify_precisions

    reports = []
    for kind in EXPORT_KINDS:
        # One directory per controller: each has its own Makefile and CMakeLists.txt.
        exported = export_controller(robot, gains, folder.path / "c" / kind, kind=kind)
        folder.record(f"c/{kind}/{name}" for name in export_file_names("omni", kind))
        # The double export is written; the float twin is verified in a scratch directory.
        reports.extend(verify_precisions(exported))
    return reports


def run_pipeline(
    robot: RobotParams | None = None,
    *,
    spec: PDSpec | None = None,
    uncertainty: UncertaintySpec | None = None,
    sample_rate: float = 1000.0,
    bound: str = "auto",
    velocity_envelope: tuple[float, float, float] | None = None,
    out_dir: str | Path = "omni_out",
    progress: Callable[[str], None] | None = None,
    force: bool = False,
    out_option: str = "out_dir",
    start: str | None = None,
    scenarios: Any = None,
    join_time: float | Sequence[float] | None = None,
) -> PipelineResult:
    """Run derive, tune, simulate, export and report (module docstring) into ``out_dir``.

    Parameters
    ----------
    robot : RobotParams, optional
        Default ``RobotParams.default()``.
    spec : PDSpec, optional
        The PD spec of :func:`design.tune.tune`. With neither ``spec`` nor ``start`` the
        design is chosen (:func:`omni_toolbox.app.selection.choose_design`: the best
        certified one) and the paper's design (``omega_n = 10``, step start) is simulated
        beside it; a ``start`` alone means ``omega_n = 10``, ``zeta = 1``.
    start : {"step", "shaped"}, optional
        How the design scenarios start (:mod:`design.start`); with a ``spec``, default step.
    scenarios : optional
        The design scenarios of :func:`design.tune.tune`; default the paper's line and circle.
        The simulations run the paper's line and circle whatever they are.
    join_time : float or sequence of float, optional
        With ``start="shaped"``: the join times of :func:`design.tune.tune`.
    uncertainty : UncertaintySpec, optional
        Default the documented default box.
    sample_rate : float
        Controller rate, Hz.
    bound : {"auto", "voltage", "layer"}
        How ``delta`` is bounded (:func:`design.tune.tune`).
    velocity_envelope : 3 floats, optional
        Bound of ``|P_w'|`` that ``delta`` covers (:func:`design.tune.tune`).
    out_dir : path
        Created if missing. Its files are guarded by the manifest of
        :mod:`omni_toolbox.app.outputs`: the pipeline replaces only its own
        unchanged earlier output (:func:`planned_outputs`), and stops before any
        work if it would replace another file.
    progress : callable, optional
        Called with each stage's name (:data:`STAGES`) as it starts.
    force : bool
        Replace files of the folder that the toolbox did not write, or that changed since.
    out_option : str
        How messages name ``out_dir`` (``"--out"`` for the command line).

    Raises
    ------
    OutputConflictError
        If a file to be written exists and is not the toolbox's unchanged
        output (and ``force`` is False); nothing has been computed yet.
    OutputPathError
        If ``out_dir`` is a file or cannot be created.
    """
    from design.tune import DEFAULT_SCENARIOS
    from omni_toolbox.app.report import write_report
    from omni_toolbox.app.selection import choose_design
    from omni_toolbox.sensing import EncoderSensing

    robot = RobotParams.default() if robot is None else robot
    uncertainty = UncertaintySpec.default() if uncertainty is None else uncertainty
    seconds: dict[str, float] = {}

    def stage(name: str) -> float:
        if progress is not None:
            progress(name)
        return time.perf_counter()

    # Checked before any work; a rejected spec or an interruption removes the folders it made.
    automatic = spec is None and start is None
    planned = planned_outputs(automatic)
    with OutputFolder.prepare(out_option, Path(out_dir), planned, force=force) as folder:
        began = stage("derive")
        checks = _derive_stage(robot)
        seconds["derive"] = time.perf_counter() - began

        began = stage("tune")
        # The pipeline does not stop for drives that cannot deliver: it carries on with
        # the design marked not certified, and the report opens by saying so.
        choice = choose_design(
            robot,
            spec=spec,
            start=start,
            options=dict(
                robot=robot,
                uncertainty=uncertainty,
                sample_time=1.0 / sample_rate,
                bound=bound,
                velocity_envelope=velocity_envelope,
                scenarios=DEFAULT_SCENARIOS if scenarios is None else scenarios,
                **({} if join_time is None else {"join_time": join_time}),
            ),
        )
        design = choice.chosen
        folder.write({"gains.toml": design.gains.to_toml})
        seconds["tune"] = time.perf_counter() - began

        began = stage("simulate")
        perturbed = perturbed_case(robot, uncertainty)
        # The model-based observer: with the filtered difference, the ISMC's high
        # equivalent derivative gain amplifies the encoder quantisation (chattering).
        encoder = EncoderSensing(velocity="observer")
        cases = _simulate_stage(robot, design, perturbed, encoder, folder)
        paper_cases = []
        if automatic:
            # The paper's design from its step start: the reproduction of its figures.
            paper = choice.paper or design
            paper_cases = _simulate_stage(robot, paper, perturbed, encoder, folder, PAPER_PREFIX)
        seconds["simulate"] = time.perf_counter() - began

        began = stage("export")
        exports = _export_stage(robot, design.gains, folder)
        seconds["export"] = time.perf_counter() - began

        began = stage("report")
        result = PipelineResult(
            folder.path,
            robot,
            design,
            [(c.label, c.passed, c.detail) for c in checks],
            cases,
            exports,
            seconds,
            derivation=checks,
            perturbed=perturbed,
            encoder=encoder,
            choice=choice,
            paper_cases=paper_cases,
        )
        folder.write({"report.md": lambda path: write_report(result, path)})
        seconds["report"] = time.perf_counter() - began
        folder.commit()
    # The run wrote into a temporary folder (app.manifest): its paths, moved into place.
    moved = folder.moved
    cases, paper_cases = (
        [
            dataclasses.replace(
                case,
                figure=moved(case.figure),
                signals_figure=moved(case.signals_figure),
                csv=moved(case.csv),
            )
            for case in group
        ]
        for group in (result.cases, result.paper_cases)
    )
    exports = [
        dataclasses.replace(report, directory=moved(Path(report.directory)))
        for report in result.exports
    ]
    return dataclasses.replace(
        result,
        out_dir=folder.path,
        cases=cases,
        paper_cases=paper_cases,
        exports=exports,
        report=folder.target("report.md"),
    )
