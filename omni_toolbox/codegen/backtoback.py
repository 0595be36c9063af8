"""Back to back: the compiled step and reset against the Python controller on random inputs.

The inputs mix small and large errors so that both the boundary layer and the
voltage limit are exercised. For ``float`` exports the inputs are rounded to
float first and Python gets the rounded values. Difference measure: voltages
relative to the voltage limit, ``max |U_C - U_C,py| / V_max`` (the actuator's
full scale); ``s`` and the controller state relative to ``max(1, |value|)``
(absolute below one unit). Limits: :data:`~omni_toolbox.codegen.checks.B2B_LIMITS`.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.checks import B2B_LIMITS, Check
from omni_toolbox.codegen.harness import CompiledController
from omni_toolbox.control import make_controller
from omni_toolbox.signals import REFERENCE_LAYOUT

__all__ = ["back_to_back", "random_inputs"]

Array = npt.NDArray[np.float64]


def random_inputs(
    n: int, n_state: int, seed: int, *, turns: bool = True
) -> tuple[Array, Array, Array, Array]:
    """``(x, pose, velocity, ref)`` for ``n`` samples; errors of 1e-4, 1e-2 and 0.3 in turn.

    With ``turns``, every fourth ``theta_des`` is off by one turn (+-2 pi), which the
    heading wrap removes. The float back-to-back test leaves them out: single precision
    resolves a heading error near 2 pi only to 2.4e-7 rad, which ``K_d`` turns into
    about the whole float limit.
    """
    rng = np.random.default_rng(seed)
    scale = np.array([1e-4, 1e-2, 0.3])[np.arange(n) % 3][:, None]
    pose = np.column_stack([rng.uniform(-2, 2, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    velocity = np.column_stack([rng.uniform(-1, 1, (n, 2)), rng.uniform(-3, 3, n)])
    ref = REFERENCE_LAYOUT.pack(
        {
            "position": pose + scale * rng.normal(size=(n, 3)),
            "velocity": velocity + scale * rng.normal(size=(n, 3)),
            "acceleration": rng.normal(size=(n, 3)),
        }
    )
    x = scale * rng.normal(size=(n, n_state))
    # Every fourth reference heading is a whole turn away (an unwrapped reference):
    # the law's heading wrap must make no difference.
    offset = rng.choice([-1.0, 1.0], size=n) * (np.arange(n) % 4 == 3)
    if turns:
        ref[:, REFERENCE_LAYOUT.index("theta_des")] += 2.0 * math.pi * offset
    return x, pose, velocity, ref


def _relative(c: Array, py: Array) -> float:
    return float(np.max(np.abs(c - py) / np.maximum(1.0, np.abs(py)))) if c.size else 0.0


def back_to_back(compiled: CompiledController, samples: int, seed: int) -> list[Check]:
    """The back-to-back checks of ``compiled`` on ``samples`` inputs drawn with ``seed``."""
    spec = compiled.result.spec
    limit = B2B_LIMITS[spec.real]
    inputs = random_inputs(samples, spec.n_state, seed, turns=spec.real == "double")
    # Python sees exactly the values C sees (rounded to float for float exports).
    x, pose, velocity, ref = (np.asarray(a, compiled.dtype).astype(float) for a in inputs)
    controller = make_controller(spec.kind, spec.robot, spec.gains)
    output, x_next = controller.advance(x, pose, velocity, ref)
    x0 = controller.initial_state(pose, velocity, ref)
    c_voltage, c_s, c_next = compiled.step(x, pose, velocity, ref)
    c_x0 = compiled.reset(pose, velocity, ref)
    v_max = spec.robot.voltage_limit
    saturated = float(np.mean(np.abs(output.voltage) >= v_max * (1 - 1e-12)))
    checks = [
        Check(
            f"b2b step voltage / V_max ({samples} inputs)",
            float(np.max(np.abs(c_voltage - output.voltage))) / v_max,
            limit,
        ),
        Check("b2b step s, rel. to max(1,|s|)", _relative(c_s, output.s), limit),
        Check("b2b step x_next, rel. to max(1,|x|)", _relative(c_next, x_next), limit),
        Check("b2b reset x0, rel. to max(1,|x|)", _relative(c_x0, x0), limit),
        Check("b2b share of saturated voltages", saturated, None),
    ]
    if spec.info.boundary_layer:
        phi = np.array(spec.gains.column("phi"))
        inside = float(np.mean(np.abs(output.s) < phi))
        checks.append(Check("b2b share of s inside the boundary layer", inside, None))
    return checks
