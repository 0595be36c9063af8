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
   :func:`perturbed_case`). The robot's voltage limit applies throughout
   (:mod:`omni_toolbox.app.simulation_stage`).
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
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from omni_toolbox import controllers
from omni_toolbox.app.manifest import OutputFolder, export_file_names
from omni_toolbox.app.results import PerturbedPlant, PipelineResult, SimulationCase
from omni_toolbox.app.simulation_stage import (
    PAPER_PREFIX,
    case_files,
    equivalent_pid_gains,
    overshoot,
    peak_after,
    simulate_stage,
)
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import WEAKEST_SIGNS, UncertaintySpec

if TYPE_CHECKING:
    from derivation.checks import CheckReport
    from design.specs import PDSpec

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


def planned_outputs(automatic: bool = False) -> tuple[str, ...]:
    """Every file the pipeline writes, relative to its output folder (``app.outputs``).

    ``automatic``: the design is chosen, and the paper's design is simulated beside it
    (:func:`omni_toolbox.app.simulation_stage.case_files`).
    """
    names = ["gains.toml", "report.md", *case_files(automatic)]
    for kind in EXPORT_KINDS:
        names += [f"c/{kind}/{name}" for name in export_file_names("omni", kind)]
    return tuple(names)


def _derive_stage(robot: RobotParams) -> CheckReport:
    from derivation.checks import run_checks

    return run_checks(wheel_angles=robot.wheel_angles)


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


EXPORT_KINDS: Final = (controllers.ISMC.name, controllers.BASELINE.name)
"""The design exports the ISMC it designed and the PID it compares it with."""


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
        cases = simulate_stage(robot, design, perturbed, encoder, folder)
        paper_cases = []
        if automatic:
            # The paper's design from its step start: the reproduction of its figures.
            paper = choice.paper or design
            paper_cases = simulate_stage(robot, paper, perturbed, encoder, folder, PAPER_PREFIX)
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
