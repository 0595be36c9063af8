"""The fail-safe contract of the C API, checked on the compiled export.

* **Non-finite inputs.** Each of the 15 input elements (``pose``, ``velocity``,
  ``ref``) is set in turn to NaN, +Inf and -Inf in one step of a running
  controller: the step must return ``ERR_INPUT``, write 0 V to every wheel and
  0 to ``s``, and leave the state bit for bit as it was; the next clean step
  must equal, bit for bit, the step of a twin controller that never saw the
  bad sample. ``<api>_reset`` must reject the same inputs without touching the state.
* **Huge finite inputs** (velocities and references near the largest finite
  value of the type): whatever the status, the state stored stays finite.
* **Parameters** (run-time parameter exports): every element of ``p`` set in
  turn to NaN and +-Inf, and each one the law reads to a negative value, the
  smallest normal value (its reciprocal overflows) and (where it must be
  positive) 0; ``T_s`` outside its range; ``T_s rho / Phi = 1``: each must
  return ``ERR_PARAMETER`` from ``<api>_set_parameters`` and leave the state
  unchanged; the design vector must be accepted.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from omni_toolbox import laws
from omni_toolbox.codegen.backtoback import random_inputs
from omni_toolbox.codegen.checks import Check
from omni_toolbox.codegen.harness import CompiledController
from omni_toolbox.codegen.spec import (
    PARAMETER_LOWER_BOUNDS,
    SAMPLE_TIME_RANGE,
    STATUS_CODES,
    UNUSED_PARAMETERS,
)
from omni_toolbox.conventions import AXES
from omni_toolbox.signals import CONTROLLER_INPUT_LAYOUT, REFERENCE_LAYOUT

__all__ = ["BAD_VALUES", "fail_safe"]

Array = npt.NDArray[np.float64]

BAD_VALUES = (np.nan, np.inf, -np.inf)
"""The non-finite values put into each input element."""


def _inputs(compiled: CompiledController, n: int, seed: int) -> tuple[Array, Array, Array]:
    _, pose, velocity, ref = random_inputs(n, compiled.result.spec.n_state, seed)
    return tuple(np.asarray(a, compiled.dtype).astype(float) for a in (pose, velocity, ref))  # type: ignore[return-value]


def _input_checks(compiled: CompiledController, seed: int) -> list[Check]:
    code = {name: value for name, (value, _) in STATUS_CODES.items()}
    layout = CONTROLLER_INPUT_LAYOUT  # pose, velocity, ref
    cases = [(column, bad) for column in range(layout.size) for bad in BAD_VALUES]
    n = len(cases)
    start = _inputs(compiled, n, seed)
    later = tuple(a + 1e-3 for a in start)
    clean = _inputs(compiled, n, seed + 1)
    flat = layout.pack(dict(zip(layout.names, later, strict=True)))
    for row, (column, value) in enumerate(cases):
        flat[row, column] = value
    bad_inputs = tuple(layout.split(flat).values())
    disturbed, twin = compiled.states(n), compiled.states(n)
    for states in (disturbed, twin):
        compiled.api_reset(states, *start)
        compiled.api_step(states, *start)
    before = compiled.state_x(disturbed, n)
    voltage, s, status = compiled.api_step_status(disturbed, *bad_inputs)
    after = compiled.state_x(disturbed, n)
    next_disturbed = compiled.api_step_status(disturbed, *clean)
    next_twin = compiled.api_step_status(twin, *clean)
    difference = max(
        float(np.max(np.abs(a - b))) for a, b in zip(next_disturbed[:2], next_twin[:2], strict=True)
    )
    same_state = np.array_equal(compiled.state_x(disturbed, n), compiled.state_x(twin, n))
    reset_states = compiled.states(n)
    compiled.api_reset(reset_states, *start)
    reset_before = compiled.state_x(reset_states, n)
    reset_status = compiled.api_reset(reset_states, *bad_inputs)
    reset_after = compiled.state_x(reset_states, n)
    return [
        Check(
            f"fail-safe: NaN/Inf inputs not rejected by step (of {n})",
            float(np.sum(status != code["ERR_INPUT"])),
            0.0,
        ),
        Check(
            "fail-safe: nonzero voltage or s after a rejected step",
            float(np.sum(voltage != 0) + np.sum(s != 0)),
            0.0,
        ),
        Check(
            "fail-safe: state elements changed by a rejected step",
            float(np.sum(~((after == before) | (np.isnan(after) & np.isnan(before))))),
            0.0,
        ),
        Check(
            "fail-safe: next step - step without the bad sample",
            difference + (0.0 if same_state else np.inf),
            0.0,
        ),
        Check(
            f"fail-safe: NaN/Inf inputs not rejected by reset (of {n})",
            float(np.sum(reset_status != code["ERR_INPUT"])),
            0.0,
        ),
        Check(
            "fail-safe: state elements changed by a rejected reset",
            float(np.sum(reset_after != reset_before)),
            0.0,
        ),
    ]


def _huge_input_checks(compiled: CompiledController, seed: int) -> list[Check]:
    n = 200
    pose, velocity, ref = _inputs(compiled, n, seed)
    big = float(np.finfo(compiled.dtype).max) * 0.5
    rng = np.random.default_rng(seed)
    velocity = velocity * 0 + big * rng.choice([-1.0, 1.0], size=velocity.shape)
    ref = ref.copy()
    ref[:, REFERENCE_LAYOUT.slice("acceleration")] = big * rng.choice([-1.0, 1.0], size=(n, 3))
    states = compiled.states(n)
    compiled.api_reset(states, pose, np.zeros_like(velocity), ref * 0)
    compiled.api_step_status(states, pose, velocity, ref)
    x = compiled.state_x(states, n)
    return [
        Check(
            "fail-safe: non-finite state elements after huge inputs",
            float(np.sum(~np.isfinite(x))),
            0.0,
        )
    ]


def _parameter_checks(compiled: CompiledController) -> list[Check]:
    spec = compiled.result.spec
    code = {name: value for name, (value, _) in STATUS_CODES.items()}
    design = laws.law_parameters(spec.robot, spec.gains)
    names = list(laws.LAW_PARAMETERS)
    unused = UNUSED_PARAMETERS[spec.kind]
    vectors = []
    for i, name in enumerate(names):
        bad = [np.nan, np.inf, -np.inf]
        if name not in unused:
            bad += [-1.0] + ([0.0] if PARAMETER_LOWER_BOUNDS[name] == "> 0" else [])
            bad += [float(np.finfo(compiled.dtype).tiny)]  # its reciprocal overflows
        for value in bad:
            p = design.copy()
            p[i] = value
            vectors.append(p)
    # Out of the documented ranges: T_s, and T_s rho / Phi >= 1 (a boundary layer).
    ts = names.index("sample_time")
    for value in (SAMPLE_TIME_RANGE[0] / 2, SAMPLE_TIME_RANGE[1] * 2, 1.0):
        p = design.copy()
        p[ts] = value
        vectors.append(p)
    if spec.info.boundary_layer:
        for axis in AXES:
            p = design.copy()
            p[names.index(f"phi_{axis}")] = p[ts] * p[names.index(f"rho_{axis}")]
            vectors.append(p)
    n = len(vectors)
    states = compiled.states(n)
    status = compiled.set_parameters(states, np.array(vectors))
    accepted = compiled.set_parameters(compiled.states(1), design[None, :])
    _, pose, velocity, ref = random_inputs(n, spec.n_state, 3)
    # A state that refused its vector keeps the design parameters: it steps like a fresh one.
    fresh = compiled.states(n)
    after = compiled.api_step_status(states, pose, velocity, ref)
    expected = compiled.api_step_status(fresh, pose, velocity, ref)
    changed = float(np.sum(compiled.state_x(states, n) != compiled.state_x(fresh, n)))
    changed += float(np.sum(after[0] != expected[0]))
    return [
        Check(
            f"parameters: bad vectors accepted by set_parameters (of {n})",
            float(np.sum(status != code["ERR_PARAMETER"])),
            0.0,
        ),
        Check("parameters: design vector rejected", float(np.sum(accepted != code["OK"])), 0.0),
        Check("parameters: state changed by a rejected vector", changed, 0.0),
    ]


def fail_safe(compiled: CompiledController, seed: int) -> list[Check]:
    """The checks of the module docstring on ``compiled``."""
    checks = _input_checks(compiled, seed) + _huge_input_checks(compiled, seed)
    if compiled.result.spec.parametric:
        checks += _parameter_checks(compiled)
    return checks
