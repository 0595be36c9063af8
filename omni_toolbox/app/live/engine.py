"""The page's computations: each one call of the library functions the commands call.

Every function here takes picklable arguments and returns a picklable record, so that
:mod:`.service` can run it in a worker process:

* :func:`compute_design`: ``design.tune.tune`` (``allow_saturation=True``, so that an
  uncertified design is shown with the reason ``tune`` would refuse it) and
  ``design.report.design_json``, the dict ``tune --json`` prints;
* :func:`compute_fix`: the command that certifies, as ``tune``'s refusal finds it
  (``design.search.fastest`` down to omega_n 0.25 rad/s);
* :func:`compute_fastest`: ``tune --fastest`` (``design.search.fastest``);
* :func:`compute_runs`: the scenario for the nominal plant and box corners with the
  box's largest loads (``omni_toolbox.simulate.simulate_batch``);
* :func:`compute_firmware`: instructions per step and flash of the current gains on
  the emulated Cortex-M0 (fixed point) and Cortex-M4F (float).
"""

from __future__ import annotations

import os
import signal
import tempfile
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from omni_toolbox import controllers
from omni_toolbox.app.live.inputs import LiveInputs, level_of
from omni_toolbox.exceptions import OmniToolboxError

__all__ = [
    "CORNERS",
    "DesignResult",
    "FastestResult",
    "FirmwareResult",
    "FixResult",
    "RunsResult",
    "compute_design",
    "compute_fastest",
    "compute_firmware",
    "compute_fix",
    "compute_runs",
    "run_save",
    "worker_init",
]


def _stop(number: int, frame: object) -> None:
    """A worker's SIGTERM: end the task (its ``with`` blocks clean up), then the process."""
    raise SystemExit(0)


def worker_init(scratch: str | None = None) -> None:
    """Worker processes ignore Ctrl-C (the server stops them), end on SIGTERM and with the
    server, run at a lower priority than the server, and import the design code.

    ``scratch`` (the server's folder for them) becomes the temporary folder of the worker
    and of every program it starts (``TMPDIR``), so that the server can remove what a
    worker it had to kill left there.

    A thread checks every 0.2 s that the server process is still this worker's parent
    and ends the worker at once when it is not (the server was killed), so that no worker
    outlives it.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if scratch is not None:
        os.environ["TMPDIR"] = scratch
        tempfile.tempdir = scratch
    os.nice(5)  # the server's own process answers the page first
    # SIGTERM (the server stopping) unwinds the task, so that its temporary folders go:
    # not the program's start-up handler (omni_toolbox._startup), which says a command's line.
    signal.signal(signal.SIGTERM, _stop)
    warnings.simplefilter("ignore")
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.2)
        os._exit(0)

    threading.Thread(target=watch, daemon=True).start()
    import design.tune  # noqa: F401


@dataclass(frozen=True)
class DesignResult:
    """What ``tune`` designs for one :class:`LiveInputs`: the Design and its JSON, or why not."""

    design: Any | None
    data: dict[str, Any] | None
    error: str | None = None


def compute_design(inputs: LiveInputs) -> DesignResult:
    """``design.tune.tune`` with the options ``omni-toolbox tune`` passes (module docstring)."""
    from design.report import design_json
    from design.tune import tune

    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            design = tune(spec=inputs.spec, allow_saturation=True, **inputs.tune_options())
    except (OmniToolboxError, ValueError) as error:
        return DesignResult(None, None, _line(error))
    return DesignResult(design, design_json(design))


@dataclass(frozen=True)
class FixResult:
    """The design that certifies, as ``tune``'s refusal offers it, or why none does."""

    inputs: LiveInputs | None
    """The page's inputs with the fix applied (``--start shaped``, or the speed found)."""
    message: str


def compute_fix(inputs: LiveInputs) -> FixResult:
    """What ``tune`` says certifies when it refuses (its ``_fix``): first the shaped start at
    the same spec (one proof), then ``fastest`` with 3 steps (down to omega_n 0.25 rad/s)."""
    from design.search import fastest
    from design.tune import certifies

    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            if inputs.start == "step":
                shaped = inputs.replace(start="shaped")
                if certifies(shaped.spec, **shaped.tune_options())[0]:
                    return FixResult(shaped, "")
            found = fastest(inputs.spec, steps=3, **inputs.tune_options())
    except (OmniToolboxError, ValueError) as error:
        return FixResult(None, _line(error))
    return FixResult(inputs.replace(level=level_of(_spec_of(found.design))), "")


def _spec_of(design: Any) -> Any:
    """The PD spec a design records (``Gains.spec``)."""
    from design.specs import PoleSpec, TransientSpec

    spec = design.gains.spec
    if spec.get("method") == "transient":
        return TransientSpec(
            settling_time=float(spec["settling_time"]), overshoot=float(spec["overshoot_percent"])
        )
    return PoleSpec(omega_n=float(spec["omega_n"]), zeta=float(spec["zeta"]))


@dataclass(frozen=True)
class FastestResult:
    """``tune --fastest``: the level found and the search's lines, or why it failed."""

    level: int | None
    lines: tuple[str, ...]
    error: str | None = None


def compute_fastest(inputs: LiveInputs) -> FastestResult:
    """``design.search.fastest`` for the form and shape of ``inputs`` (``tune --fastest``)."""
    from design.search import describe, fastest

    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            found = fastest(inputs.spec, **inputs.tune_options())
    except (OmniToolboxError, ValueError) as error:
        return FastestResult(None, (), _line(error))
    return FastestResult(level_of(_spec_of(found.design)), tuple(describe(found)))


CORNERS: tuple[tuple[str, dict[str, float] | None], ...] = (
    ("nominal", None),
    (
        "weakest corner",
        {
            "mass": 1.0,
            "inertia": 1.0,
            "torque_constant": -1.0,
            "armature_resistance": 1.0,
            "wheel_radius": 1.0,
        },
    ),
    (
        "strongest corner",
        {
            "mass": -1.0,
            "inertia": -1.0,
            "torque_constant": 1.0,
            "armature_resistance": -1.0,
            "wheel_radius": -1.0,
        },
    ),
    (
        "heavy, strong motors",
        {
            "mass": 1.0,
            "inertia": 1.0,
            "torque_constant": 1.0,
            "armature_resistance": -1.0,
            "wheel_radius": -1.0,
        },
    ),
)
"""The plants simulated: the nominal one unloaded, three corners of the box with its largest
loads (force on x and the torque, constant in the world frame, as ``design``'s perturbed case)."""

_POINTS = 400
"""Samples kept per run for the plots."""


@dataclass(frozen=True)
class RunsResult:
    """The ISMC on one scenario for the plants of :data:`CORNERS` (arrays per run)."""

    scenario: str
    labels: tuple[str, ...]
    t: np.ndarray
    position_error_mm: np.ndarray
    """``|(e_x, e_y)|`` per run, mm, ``(runs, N)``."""
    heading_error_deg: np.ndarray
    """``|e_theta|`` per run, deg."""
    voltage: np.ndarray
    """Largest ``|u_i|`` over the wheels per run, V."""
    surface_ratio: np.ndarray
    """Largest ``|s| / Phi`` over the axes per run."""
    voltage_limit: float
    error: str | None = None


def compute_runs(design: Any, inputs: LiveInputs, scenario: str) -> RunsResult:
    """``simulate_batch`` of the ISMC with ``design``'s gains on ``scenario`` (:data:`CORNERS`)."""
    from omni_toolbox.disturbances import ConstantLoad
    from omni_toolbox.params import stack_params
    from omni_toolbox.scenarios import SCENARIOS
    from omni_toolbox.simulate import simulate_batch

    case = SCENARIOS[scenario]
    box = inputs.uncertainty
    robots = []
    loads: list[tuple[Any, ...]] = []
    for _, signs in CORNERS:
        if signs is None:
            robots.append(inputs.robot)
            loads.append(())
        else:
            robots.append(box.perturb(inputs.robot, signs))
            loads.append((ConstantLoad(fx=float(box.force), fy=0.0, m=float(box.torque)),))
    gains = design.gains
    steps = round(case.duration / gains.sample_time)
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            runs = simulate_batch(
                controllers.ISMC.name,
                case.trajectory,
                case.initial_pose,
                robot=inputs.robot,
                plant_robot=stack_params(robots),
                gains=gains,
                disturbances=loads,
                duration=case.duration,
                log_every=max(1, steps // _POINTS),
                threads=1,
            )
    except (OmniToolboxError, ValueError, OSError) as error:
        empty = np.zeros((0, 0))
        return RunsResult(scenario, (), np.zeros(0), empty, empty, empty, empty, 0.0, _line(error))
    phi = np.array(gains.column("phi"))
    return RunsResult(
        scenario=scenario,
        labels=tuple(name for name, _ in CORNERS),
        t=np.asarray(runs.t),
        position_error_mm=1e3 * np.hypot(runs.error[..., 0], runs.error[..., 1]),
        heading_error_deg=np.degrees(np.abs(runs.error[..., 2])),
        voltage=np.max(np.abs(runs.voltage), axis=-1),
        surface_ratio=np.max(np.abs(runs.s) / phi, axis=-1),
        voltage_limit=float(runs.voltage_limit),
    )


@dataclass(frozen=True)
class FirmwareResult:
    """Instructions per step and flash per target, or why they could not be measured."""

    rows: tuple[tuple[str, str, float, int], ...]
    """``(target, arithmetic, instructions per step, flash bytes)``."""
    error: str | None = None


def compute_firmware(robot: Any, gains: Any) -> FirmwareResult:
    """Build the ISMC export of ``gains`` for the Cortex-M4F (float) and M0 (fixed); run it.

    The float build runs under QEMU by ``omni_toolbox.firmware.run_pil`` (``export
    --real float --pil cortex-m4f``), the fixed-point one by the fixed export's own
    processor-in-the-loop run (``export --real fixed --pil cortex-m0``), on the
    tracking inputs that command uses.
    """
    from omni_toolbox.codegen import export_controller
    from omni_toolbox.codegen.fixed.checks.verify import layer_inputs
    from omni_toolbox.codegen.fixed.export import export_fixed
    from omni_toolbox.firmware import require_tools, run_fixed_pil, run_pil

    try:
        require_tools()
        with tempfile.TemporaryDirectory(prefix="omni-live-") as scratch, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            root = Path(scratch)
            exported = export_controller(
                robot,
                gains,
                root / "float",
                kind=controllers.ISMC.name,
                prefix="omni",
                real="float",
                robot_source="omni-toolbox app",
                gains_source="omni-toolbox app",
            )
            report = run_pil(exported, ["cortex-m4f"], samples=64, scenarios=("line",))
            m4 = report.results[0]
            fixed = export_fixed(
                robot,
                gains,
                root / "fixed",
                kind=controllers.ISMC.name,
                prefix="omni",
                robot_source="omni-toolbox app",
                gains_source="omni-toolbox app",
            )
            law = fixed.law
            track = run_fixed_pil(
                law,
                fixed.directory,
                fixed.api,
                layer_inputs(law, fixed.gains.column("kd"), 20, 1),
                target="cortex-m0",
            )
    except (OmniToolboxError, ValueError, OSError) as error:
        return FirmwareResult((), _line(error))
    return FirmwareResult(
        (
            ("cortex-m0", "fixed", float(track.instructions_per_step), int(track.flash_bytes)),
            ("cortex-m4f", "float", float(m4.instructions_per_step), int(m4.text_bytes)),
        )
    )


def _line(error: BaseException) -> str:
    """An error as one line."""
    return " ".join(str(error).split()) or type(error).__name__


def cpu_count() -> int:
    """Usable cores."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def run_save(
    kind: str, folder: Path, inputs: LiveInputs, design: Any, gains_file: str | None
) -> str:
    """A save button's work in a worker (:mod:`.saving`): the line the page shows."""
    from omni_toolbox.app.live import saving

    try:
        if kind == "report":
            return saving.save_report(folder, inputs, gains_file)
        return saving.save_export(folder, inputs, design, gains_file)
    except (OmniToolboxError, OSError) as error:
        return f"error: {_line(error)}"
