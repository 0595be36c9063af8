"""The drift of a fixed-point law under held inputs over a declared duration.

While the inputs do not change (a robot held against an obstacle, a wheel clamped), an
error the fixed-point arithmetic makes in the integral update is the same on every
sample, and the integral drifts away from the double law's. :func:`measure_hold` holds
:data:`HOLD_ROWS` random inputs of the range (:mod:`.inputs`, from random states of the
range) for a declared duration (:data:`HOLD_SECONDS` by default) in both laws and returns
the largest ``|dV/dx (x_fixed - x_double)|`` (the voltages before the clamp, first order:
what the drift does to them once the wheel leaves the clamp; as
:attr:`.accuracy.Accuracy.state_voltage`) over the rows and over :data:`CHECKS` instants
spread evenly over the hold (the drift need not grow monotonically: it is measured
throughout, not only at the end).

Ten seconds are 10,000 samples at 1 ms: too many for the NumPy model, so with a C
compiler the hold runs in the export's own C (built with the batch harness of
:mod:`.harness`, which :mod:`.verify` checks bit for bit against the model) and in the
double law generated to C by CasADi; about 1.5 s per law. Without one it runs in the
model and CasADi's virtual machine (the same figures, some 100 times slower).
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from omni_toolbox import laws
from omni_toolbox.codegen.fixed.checks.inputs import operating_inputs, parameter_rows
from omni_toolbox.codegen.fixed.lowering.lowered import FixedLaw
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

__all__ = ["CHECKS", "HOLD_ROWS", "HOLD_SECONDS", "MAX_HOLD_SECONDS", "Hold", "measure_hold"]

HOLD_SECONDS = 10.0
"""The declared duration of a held input by default, s."""

MAX_HOLD_SECONDS = 600.0
"""The longest duration accepted, s (600,000 samples at 1 ms)."""

HOLD_ROWS = 200
"""Held inputs measured (random rows of the range, most of them clamp a wheel)."""

CHECKS = 100
"""Instants of the hold at which the drift is measured, evenly spread, the end included."""

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Hold:
    """What :func:`measure_hold` found.

    Attributes
    ----------
    voltage : float
        ``max |dV/dx (x_fixed - x_double)|`` over the rows and the instants, V.
    seconds : float
        The duration held, s.
    steps : int
        Samples held, ``round(seconds / T_s)``.
    worst_at : float
        When the largest drift was seen, s after the start of the hold.
    rows : int
        Held inputs measured.
    engine : str
        ``"C"`` (the export's C and CasADi's generated C) or ``"model"`` (NumPy, CasADi).
    """

    voltage: float
    seconds: float
    steps: int
    worst_at: float
    rows: int
    engine: str


def check_hold_seconds(seconds: object, sample_time: float | None = None) -> float:
    """``seconds`` if it is a duration in ``(0, MAX_HOLD_SECONDS]`` (of at least one
    ``sample_time`` where given); ParameterError led by ``hold_seconds`` otherwise (the CLI
    names it ``--hold-duration``)."""
    try:
        value = float(seconds)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = float("nan")
    if not 0.0 < value <= MAX_HOLD_SECONDS:
        raise ParameterError(
            f"hold_seconds must be a duration in (0, {MAX_HOLD_SECONDS:g}] s, got {seconds!r}"
        )
    if sample_time is not None and value < sample_time:
        raise ParameterError(
            f"hold_seconds {value:g} s is shorter than one sample; expected at least the"
            f" sample time {sample_time:g} s"
        )
    return value


def _double_step(law: FixedLaw, robot: RobotParams, gains: Gains) -> Any:
    """The double law as ``step(x, u, p) -> (x_next, x)`` of :func:`~omni_toolbox.compiled.
    compile_stepper`: the held inputs in ``p`` (pose, velocity, ref, then the law's
    parameters), ``u`` unused, the accumulators saturated at their bounds as the
    fixed-point law saturates them, and the state before the step logged."""
    import casadi as ca

    n_p = len(laws.LAW_PARAMETERS) if law.parameters is not None else 0
    x, u, p = ca.SX.sym("x", law.n_state), ca.SX.sym("u", 1), ca.SX.sym("p", 15 + n_p)
    pose, velocity, ref = p[0:3], p[3:6], p[6:15]
    if law.parameters is None:
        x_next = laws.law_function(law.kind, robot, gains)(x, pose, velocity, ref)[2]
    else:
        function = laws.parametric_law_function(law.kind, robot.wheel_angles)
        x_next = function(x, pose, velocity, ref, p[15:])[2]
    bounds = ca.DM(list(law.integral_bounds))
    k = len(law.integral_bounds)
    clipped = ca.vertcat(ca.fmin(ca.fmax(x_next[:k], -bounds), bounds), x_next[k:])
    return ca.Function("omni_held_double", [x, u, p], [clipped, x])


def measure_hold(
    law: FixedLaw,
    robot: RobotParams,
    gains: Gains,
    *,
    seconds: float = HOLD_SECONDS,
    source: Path | None = None,
    api: str | None = None,
    rows: int = HOLD_ROWS,
    seed: int = 0,
    engine: str = "auto",
) -> Hold:
    """The drift of ``law`` under inputs held for ``seconds`` (module docstring).

    ``source``: a folder holding ``<api>.h`` and ``<api>.c`` of ``law`` (the C engine);
    ``engine``: ``"C"``, ``"model"`` or ``"auto"`` (C where ``source`` is given and ``cc``
    is on PATH). ``robot`` and ``gains`` are the baked ones (with run-time parameters, the
    wheel layout and the design values).
    """
    seconds = check_hold_seconds(seconds)
    steps = max(1, round(seconds / gains.sample_time))
    checks = min(CHECKS, steps)
    every = -(-steps // checks)  # ceil: the hold is at least the declared duration
    steps = every * checks
    if engine == "auto":
        engine = "C" if source is not None and shutil.which("cc") is not None else "model"
    ints, real = operating_inputs(law, gains.column("kd"), rows, seed + 1)
    p_int, p_si = (None, None)
    if law.parameters is not None:
        p_int, p_si = parameter_rows(law, rows, seed + 2)
    p_double = np.zeros((rows, 0)) if p_si is None else np.asarray(p_si, dtype=np.float64)
    if engine == "C":
        from omni_toolbox.codegen.fixed.checks.harness import compile_fixed

        assert source is not None and api is not None
        with tempfile.TemporaryDirectory(prefix="omni-hold-") as folder:
            compiled = compile_fixed(law, Path(source), api, build=Path(folder))
            status, fixed_states = compiled.held(
                ints[0], *ints[1:], p_int, checks=checks, every=every
            )
    else:
        status, fixed_states = _model_hold(law, ints, p_int, checks, every)
    from omni_toolbox.compiled import compile_stepper

    stepper = compile_stepper(_double_step(law, robot, gains))
    held = np.hstack([real[1], real[2], real[3], p_double])
    # One step more than held: the state before each step is logged, every `every` steps.
    _, logged = stepper.run(real[0], np.zeros((steps + 1, 1)), held, log_every=every)
    double_states = logged[:, 1 : checks + 1]
    from omni_toolbox.codegen.fixed.checks.accuracy import _state_effect

    effect = _state_effect(law, robot, gains)
    valid = status == 0
    worst, worst_at = 0.0, 0.0
    scale = 2.0 ** np.asarray(law.state_fracs)
    for c in range(checks):
        dx = fixed_states[:, c] / scale - double_states[:, c]
        drift = effect(double_states[:, c], *real[1:], p_si, dx)[valid]
        top = float(np.max(drift, initial=0.0))
        if top > worst:
            worst, worst_at = top, (c + 1) * every * gains.sample_time
    return Hold(
        voltage=worst,
        seconds=steps * gains.sample_time,
        steps=steps,
        worst_at=worst_at,
        rows=rows,
        engine=engine,
    )


def _model_hold(
    law: FixedLaw,
    ints: tuple[IntArray, IntArray, IntArray, IntArray],
    p_int: IntArray | None,
    checks: int,
    every: int,
) -> tuple[IntArray, IntArray]:
    """The model's ``(status, states)`` of :meth:`.harness.CompiledFixed.held`."""
    x = ints[0]
    status = np.zeros(len(x), dtype=np.int64)
    states = np.empty((len(x), checks, law.n_state), dtype=np.int64)
    for c in range(checks):
        for _ in range(every):
            step_status, _, _, x = law.evaluate_step(x, *ints[1:], p_int)
            status = np.where(status == 0, step_status, status)
        states[:, c] = x
    return status, states


def with_hold(accuracy: Any, hold: Hold) -> Any:
    """``accuracy`` (:class:`.accuracy.Accuracy`) with its held figure from ``hold``."""
    return dataclasses.replace(
        accuracy, held_voltage=hold.voltage, held_seconds=hold.seconds, hold=hold
    )
