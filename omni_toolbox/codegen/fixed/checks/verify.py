"""Verify a fixed-point export: C = model bit for bit, error against double, in the loop.

:func:`verify_fixed` compiles ``<api>.c`` under the strict flags and checks:

1. **No floating point**: no ``float``/``double`` in the C files, no float helper
   (``__aeabi_f*``, ``__aeabi_d*``, ``__addsf3``, ``__muldf3``, ...) in the object.
2. **Bit for bit**: step and reset of the C against :mod:`.model` on ``samples``
   random inputs of the operating range (statuses, voltages, ``s``, states); the step
   also built with the products of a Cortex-M0 (``-DFX_MUL_HALVES``).
3. **Against double**: the same inputs through the double CasADi law: ``max |dV|``
   at most 5 mV, ``max |ds| / Phi`` at most 1e-4 (ISMC).
4. **Software in the loop**: the compiled step on the plant of eq. (9) over the
   paper's scenarios, against the compiled double simulator (the ideal PD
   response for the ISMC): position error within 2e-4 m, and no step refused as
   outside the declared range (which would be the cause of a larger error).
5. **No unintended events**: the model's counts of values outside their range.

With run-time parameters (``--parameters vector``) every input row has its own
parameter vector, drawn from the declared box (:func:`parameter_rows`); the double
law is the parametric one with those values; ``set_parameters`` must equal the model
(statuses and ``q``) and refuse every row pushed just outside one bound; the loop runs
on the design values.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.build import run_tool
from omni_toolbox.codegen.checks import Check, VerificationReport
from omni_toolbox.codegen.fixed.checks.accuracy import SEQUENCE_STEPS, VOLTAGE_TARGET, measure
from omni_toolbox.codegen.fixed.checks.harness import CompiledFixed, compile_fixed
from omni_toolbox.codegen.fixed.checks.hold import HOLD_SECONDS, measure_hold
from omni_toolbox.codegen.fixed.checks.inputs import (
    layer_inputs,
    operating_inputs,
    outside_rows,
    parameter_rows,
)
from omni_toolbox.codegen.fixed.export import FixedExportResult
from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
from omni_toolbox.compile_cache import run_process

__all__ = [
    "FIXED_LIMITS",
    "FLOAT_SYMBOL",
    "FLOAT_WORD",
    "layer_inputs",
    "operating_inputs",
    "outside_rows",
    "parameter_rows",
    "verify_fixed",
]

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

FIXED_LIMITS = {"voltage": VOLTAGE_TARGET, "s_over_phi": 1e-4, "sil": 2e-4}
"""Limits: ``max |dV|`` (V), ``max |ds|/Phi``, SIL position difference (m)."""
FLOAT_WORD = re.compile(r"\b(float|double|long double|_Complex)\b")
"""Floating types in C text."""
FLOAT_SYMBOL = re.compile(
    r"__aeabi_[fd]\w*|__aeabi_[ui]2[fd]|__(add|sub|mul|div|neg)[sd]f3|__(fix|float)\w*[sd]f\w*"
    r"|\b(sin|cos|sqrt|fabs|floor)f?\b"
)
"""Soft-float helpers and libm calls in ``nm`` output."""


def _no_float_checks(result: FixedExportResult, compiled_object: Path) -> list[Check]:
    text = result.header.read_text() + result.source.read_text()
    words = len(FLOAT_WORD.findall(re.sub(r"/\*.*?\*/", "", text, flags=re.S)))
    symbols = run_process(["nm", str(compiled_object)]).stdout
    helpers = len(FLOAT_SYMBOL.findall(symbols))
    return [
        Check("floating types in the C (count)", float(words), 0.0),
        Check("float helpers or libm in the object (nm, count)", float(helpers), 0.0),
    ]


def _parameter_checks(law: FixedLaw, compiled: CompiledFixed, p: IntArray) -> list[Check]:
    """set_parameters: C = model on the rows ``p`` and on rows just outside the box."""
    outside = outside_rows(law)
    rows = np.concatenate([p, outside])
    model, c = law.evaluate_setup(rows), compiled.setup(rows)
    differ = sum(int(np.count_nonzero(a != b)) for a, b in zip(model, c, strict=True))
    accepted = int(np.count_nonzero(c[0][len(p) :] == 0))
    return [
        Check("C != model: set_parameters (statuses and q)", float(differ), 0.0),
        Check(
            f"parameters one LSB outside their range accepted (of {len(outside)})",
            float(accepted),
            0.0,
        ),
    ]


def _loop(
    compiled: CompiledFixed, law: FixedLaw, result: FixedExportResult, name: str
) -> tuple[float, int]:
    """Scenario ``name`` with the C in the loop: the largest position difference from the
    simulator's, and the number of steps the C refused (outside the declared range)."""
    from omni_toolbox.disturbances import disturbance_parameters
    from omni_toolbox.plant import plant_parameters, step_function
    from omni_toolbox.scenarios import SCENARIOS
    from omni_toolbox.simulate import simulate

    robot = result.robot
    run = simulate(law.kind, SCENARIOS[name], robot=robot, gains=result.gains)
    plant = step_function(robot.wheel_angles)
    p_plant, p_dist = plant_parameters(robot), disturbance_parameters(())
    t_s = result.gains.sample_time
    n = robot.n_wheels
    state = np.zeros(6 + n)
    state[:3] = run.pose[0]
    x = np.zeros((1, law.n_state), dtype=np.int64)
    errors = np.empty((len(run.t), 2))
    refused = 0
    for k, ref in enumerate(run.reference):
        pose, velocity = state[None, :3], state[None, 3:6]
        errors[k] = ref[:2] - pose[0, :2]
        p, v, r = (
            law.to_int("pose", pose),
            law.to_int("velocity", velocity),
            law.to_int("ref", ref[None, :]),
        )
        if k == 0:
            _, x = compiled.reset(x, p, v, r)
        status, voltage, _, x = compiled.step(x, p, v, r)
        refused += int(np.count_nonzero(status))
        volts = voltage[0] / 2.0**law.voltage_frac
        state = np.asarray(plant(state, volts, run.t[k], t_s, p_plant, p_dist)).ravel()
    return float(np.max(np.abs(errors - run.error[:, :2]))), refused


def _rows_differing(model: tuple[IntArray, ...], c: tuple[IntArray, ...]) -> int:
    """Rows where any output of the step differs between the model and the C, per output."""
    return sum(
        int(np.count_nonzero(np.any(np.atleast_2d((a != b).T).T, axis=-1)))
        for a, b in zip(model, c, strict=True)
    )


def verify_fixed(
    result: FixedExportResult,
    *,
    samples: int = 10_000,
    seed: int = 0,
    scenarios: tuple[str, ...] = ("line", "circle"),
) -> VerificationReport:
    """The checks of the module docstring on ``result``."""
    law = result.law
    with tempfile.TemporaryDirectory(prefix="omni-verify-fixed-") as scratch:
        build = Path(scratch)

        def built(directory: Path, flags: tuple[str, ...] = ()) -> CompiledFixed:
            directory.mkdir(exist_ok=True)
            return compile_fixed(law, result.directory, result.api, build=directory, flags=flags)

        compiled = built(build)
        # The object nm reads (run_tool: run_process, CompileError with its first error line).
        run_tool(
            ["cc", "-std=c99", "-O2", "-c", str(result.source), "-o", str(build / "c.o")],
            what="cc",
        )
        checks = [Check("cc -std=c99 -Wall -Wextra -Werror -pedantic -O2 (0 = ok)", 0.0, 0.0)]
        checks += _no_float_checks(result, build / "c.o")
        accuracy = measure(law, result.robot, result.gains, samples=samples, seed=seed, held=False)
        # The C on the very inputs (and parameter rows) the model was measured on.
        x, pose, velocity, ref = accuracy.inputs
        p_int = accuracy.parameters
        differ = _rows_differing(accuracy.model, compiled.step(x, pose, velocity, ref, p_int))
        reset_model = law.evaluate_reset(pose, velocity, ref, x, p_int)
        reset_c = compiled.reset(x, pose, velocity, ref, p_int)
        differ += sum(
            int(np.count_nonzero(a != b)) for a, b in zip(reset_model, reset_c, strict=True)
        )
        checks.append(Check("C != bit-accurate model (values, step and reset)", float(differ), 0.0))
        # The products a Cortex-M0 runs (fx_mul from 16-bit halves), compiled on the host.
        m0 = built(build / "halves", ("-DFX_MUL_HALVES",))
        differ_m0 = _rows_differing(accuracy.model, m0.step(x, pose, velocity, ref, p_int))
        checks.append(
            Check("C with the M0 products (-DFX_MUL_HALVES) != model", float(differ_m0), 0.0)
        )
        if p_int is not None:
            checks += _parameter_checks(law, compiled, p_int)
        status = accuracy.model[0]
        checks.append(
            Check("inputs rejected as outside the range (count)", float(np.sum(status)), 0.0)
        )
        checks.append(
            Check(
                "model: values outside their range or int32",
                float(accuracy.events.unintended),
                0.0,
            )
        )
        checks.append(
            Check("max |V_fixed - V_double|", accuracy.voltage, FIXED_LIMITS["voltage"], "V")
        )
        checks.append(
            Check(
                f"max |V_fixed - V_double| over {SEQUENCE_STEPS}-sample sequences",
                accuracy.sequence_voltage,
                FIXED_LIMITS["voltage"],
                "V",
            )
        )
        # The drift under a held input over the export's declared duration, in its own C.
        held = measure_hold(
            law,
            result.robot,
            result.gains,
            seconds=result.accuracy.held_seconds or HOLD_SECONDS,
            source=result.directory,
            api=result.api,
            engine="C",
        )
        checks.append(
            Check(
                f"drift over {held.seconds:g} s of held inputs (C, first order)",
                held.voltage,
                FIXED_LIMITS["voltage"],
                "V",
            )
        )
        if accuracy.s_over_phi is not None:
            checks.append(
                Check(
                    "max |s_fixed - s_double| / Phi",
                    accuracy.s_over_phi,
                    FIXED_LIMITS["s_over_phi"],
                )
            )
        for name in scenarios:
            difference, refused = _loop(compiled, law, result, name)
            checks.append(
                Check(
                    f"SIL {name}: steps refused as outside the range (count)", float(refused), 0.0
                )
            )
            checks.append(
                Check(
                    f"SIL {name}: |e_C - e_simulator| (position)",
                    difference,
                    FIXED_LIMITS["sil"],
                    "m",
                )
            )
    return VerificationReport(
        api=result.api, real="fixed", directory=result.directory, checks=tuple(checks)
    )
