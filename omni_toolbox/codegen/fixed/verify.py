"""Verify a fixed-point export: C = model bit for bit, error against double, in the loop.

:func:`verify_fixed` compiles ``<api>.c`` under the strict flags and checks:

1. **No floating point**: no ``float``/``double`` in the C files, no float helper
   (``__aeabi_f*``, ``__aeabi_d*``, ``__addsf3``, ``__muldf3``, ...) in the object.
2. **Bit for bit**: step and reset of the C against :mod:`.model` on ``samples``
   random inputs of the operating range (statuses, voltages, ``s``, states).
3. **Against double**: the same inputs through the double CasADi law: ``max |dV|``
   at most 5 mV, ``max |ds| / Phi`` at most 1e-4 (ISMC).
4. **Software in the loop**: the compiled step on the plant of eq. (9) over the
   paper's scenarios, against the compiled double simulator (the ideal PD
   response for the ISMC): position error within 2e-4 m.
5. **No unintended events**: the model's counts of values outside their range.
"""

from __future__ import annotations

import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import numpy.typing as npt

from omni_toolbox import laws
from omni_toolbox.codegen.checks import Check, VerificationReport
from omni_toolbox.codegen.fixed.export import FixedExportResult
from omni_toolbox.codegen.fixed.harness import CompiledFixed, compile_fixed
from omni_toolbox.codegen.fixed.law import FixedLaw
from omni_toolbox.codegen.fixed.model import Events

__all__ = [
    "FIXED_LIMITS",
    "FLOAT_SYMBOL",
    "FLOAT_WORD",
    "layer_inputs",
    "operating_inputs",
    "verify_fixed",
]

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

FIXED_LIMITS = {"voltage": 5e-3, "s_over_phi": 1e-4, "sil": 2e-4}
"""Limits: ``max |dV|`` (V), ``max |ds|/Phi``, SIL position difference (m)."""
FLOAT_WORD = re.compile(r"\b(float|double|long double|_Complex)\b")
"""Floating types in C text."""
FLOAT_SYMBOL = re.compile(
    r"__aeabi_[fd]\w*|__aeabi_[ui]2[fd]|__(add|sub|mul|div|neg)[sd]f3|__(fix|float)\w*[sd]f\w*"
    r"|\b(sin|cos|sqrt|fabs|floor)f?\b"
)
"""Soft-float helpers and libm calls in ``nm`` output."""


def operating_inputs(
    law: FixedLaw, gains_kd: tuple[float, ...], n: int, seed: int
) -> tuple[tuple[IntArray, IntArray, IntArray, IntArray], tuple[Array, Array, Array, Array]]:
    """``n`` random inputs strictly inside the box: integers and the SI values they encode.

    The SI heading reference is the pose heading plus the wrapped error, so the
    double law (which does not wrap) sees the same error.
    """
    box = law.box
    rng = np.random.default_rng(seed)

    def u(bound: object, shape: tuple[int, ...]) -> Array:
        return rng.uniform(-1.0, 1.0, shape) * np.asarray(bound) * 0.999

    pose = np.column_stack([u(box.pose, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    error = u(box.error, (n, 3))
    ref = np.column_stack([pose + error, u(box.velocity, (n, 3)), u(box.acceleration, (n, 3))])
    velocity = u(box.velocity, (n, 3))
    x = np.zeros((n, law.n_state))
    x[:, :3] = u(law.integral_bounds, (n, 3))
    if law.n_state > 3:
        x[:, 3:] = np.asarray(gains_kd) * u(box.error, (n, 3)) + u(
            2.0 * np.asarray(box.velocity), (n, 3)
        )
    ints = (
        law.to_int("x", x),
        law.to_int("pose", pose),
        law.to_int("velocity", velocity),
        law.to_int("ref", ref),
    )
    real = []
    for array, values in zip(("x", "pose", "velocity", "ref"), ints, strict=True):
        fracs = law.state_fracs if array == "x" else law.input_fracs[array]
        out = np.empty(values.shape)
        for j, frac in enumerate(fracs):
            out[:, j] = (
                values[:, j] * (2.0 * np.pi / 2**32) if frac is None else values[:, j] / 2.0**frac
            )
        real.append(out)
    wrapped = np.angle(np.exp(1j * (real[3][:, 2] - real[1][:, 2])))
    real[3][:, 2] = real[1][:, 2] + wrapped
    return ints, (real[0], real[1], real[2], real[3])


def layer_inputs(
    law: FixedLaw, gains_kd: tuple[float, ...], n: int, seed: int
) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    """``n`` integer inputs of normal operation: small errors, the state of a reset there.

    Position errors of 0.1 % and velocity errors of 1 % of the box, so ``s`` is inside the
    boundary layer and (almost) no wheel clamps: the path a tracking step takes.
    """
    _, (_, pose, velocity, ref) = operating_inputs(law, gains_kd, n, seed)
    ref = np.column_stack(
        [
            pose + 1e-3 * (ref[:, :3] - pose),
            velocity + 1e-2 * (ref[:, 3:6] - velocity),
            1e-2 * ref[:, 6:],
        ]
    )
    p, v, r = law.to_int("pose", pose), law.to_int("velocity", velocity), law.to_int("ref", ref)
    _, x = law.evaluate_reset(p, v, r, np.zeros((n, law.n_state), dtype=np.int64))
    return x, p, v, r


def _no_float_checks(result: FixedExportResult, compiled_object: Path) -> list[Check]:
    text = result.header.read_text() + result.source.read_text()
    words = len(FLOAT_WORD.findall(re.sub(r"/\*.*?\*/", "", text, flags=re.S)))
    symbols = subprocess.run(
        ["nm", str(compiled_object)], capture_output=True, text=True, check=False
    ).stdout
    helpers = len(FLOAT_SYMBOL.findall(symbols))
    return [
        Check("floating types in the C (count)", float(words), 0.0),
        Check("float helpers or libm in the object (nm, count)", float(helpers), 0.0),
    ]


def _loop(compiled: CompiledFixed, law: FixedLaw, result: FixedExportResult, name: str) -> float:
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
        _, voltage, _, x = compiled.step(x, p, v, r)
        volts = voltage[0] / 2.0**law.voltage_frac
        state = np.asarray(plant(state, volts, run.t[k], t_s, p_plant, p_dist)).ravel()
    return float(np.max(np.abs(errors - run.error[:, :2])))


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
        compiled = compile_fixed(
            result.directory,
            result.api,
            n_state=law.n_state,
            n_wheels=len(law.step.outputs["voltage"]),
            build=build,
        )
        subprocess.run(
            ["cc", "-std=c99", "-O2", "-c", str(result.source), "-o", str(build / "c.o")],
            check=True,
            capture_output=True,
        )
        checks = [Check("cc -std=c99 -Wall -Wextra -Werror -pedantic -O2 (0 = ok)", 0.0, 0.0)]
        checks += _no_float_checks(result, build / "c.o")
        ints, real = operating_inputs(law, result.gains.column("kd"), samples, seed)
        x, pose, velocity, ref = ints
        events = Events()
        model = law.evaluate_step(x, pose, velocity, ref, events=events)
        c = compiled.step(x, pose, velocity, ref)
        differ = sum(
            int(np.count_nonzero(np.any(np.atleast_2d((a != b).T).T, axis=-1)))
            for a, b in zip(model, c, strict=True)
        )
        reset_model = law.evaluate_reset(pose, velocity, ref, x)
        reset_c = compiled.reset(x, pose, velocity, ref)
        differ += sum(
            int(np.count_nonzero(a != b)) for a, b in zip(reset_model, reset_c, strict=True)
        )
        checks.append(Check("C != bit-accurate model (values, step and reset)", float(differ), 0.0))
        status = model[0]
        checks.append(
            Check("inputs rejected as outside the range (count)", float(np.sum(status)), 0.0)
        )
        checks.append(
            Check("model: values outside their range or int32", float(events.unintended), 0.0)
        )
        function = laws.law_function(law.kind, result.robot, result.gains)
        out = function(real[0].T, real[1].T, real[2].T, real[3].T)
        voltage = np.asarray(out[0]).T
        dv = float(np.max(np.abs(model[1] / 2.0**law.voltage_frac - voltage)))
        checks.append(Check("max |V_fixed - V_double|", dv, FIXED_LIMITS["voltage"], "V"))
        if law.kind == "ismc":
            s = np.asarray(out[1]).T
            phi = np.asarray(result.gains.column("phi"))
            ds = float(np.max(np.abs(model[2] / 2.0 ** np.asarray(law.s_fracs) - s) / phi))
            checks.append(Check("max |s_fixed - s_double| / Phi", ds, FIXED_LIMITS["s_over_phi"]))
        for name in scenarios:
            difference = _loop(compiled, law, result, name)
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
