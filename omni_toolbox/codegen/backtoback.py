"""Back to back: the compiled step and reset against the Python controller on random inputs.

The inputs mix small and large errors so that both the boundary layer and the
voltage limit are exercised. For ``float`` exports the inputs are rounded to
float first and Python gets the rounded values. Difference measure: voltages
relative to the voltage limit, ``max |U_C - U_C,py| / V_max`` (the actuator's
full scale); ``s`` and the controller state relative to ``max(1, |value|)``
(absolute below one unit). Limits: :data:`~omni_toolbox.codegen.checks.B2B_LIMITS`
for ``s`` and the state; for the voltages the rounding bound of the law
(:func:`voltage_rounding_bound`) on the same inputs: the largest error within the
largest bound, and each input's error within its own bound (a ratio at most 1).

The voltage limit is derived, not a constant, because the rounding error of
``U_C = B_w^+ (P_des'' - A_w P_w' - U)`` scales with the operands, not with the
result: a 4-wheel robot at 45 degrees (its pseudo-inverse's entries and its PID's
terms of a few hundred volts that cancel to a few) had its float PID export 1.036e-5
``V_max`` off, above the former fixed 1e-5, with every operation correctly rounded.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from omni_toolbox import laws
from omni_toolbox.codegen.checks import B2B_LIMITS, Check
from omni_toolbox.codegen.harness import CompiledController
from omni_toolbox.control import make_controller
from omni_toolbox.gains import Gains
from omni_toolbox.laws import LawKind
from omni_toolbox.params import RobotParams
from omni_toolbox.signals import REFERENCE_LAYOUT

__all__ = ["ROUNDING_FACTOR", "back_to_back", "random_inputs", "voltage_rounding_bound"]

Array = npt.NDArray[np.float64]

ROUNDING_FACTOR = 4.0
"""``c`` of :func:`voltage_rounding_bound`: the first-order bound with ``c = 1`` held with
a margin on every export measured (the largest error was 0.53 of it: 3, 4 (45 degrees and
irregular) and 5 wheels, ISMC and PID, float and double, 2 x 10,000 inputs each); ``c = 4``
leaves room for the roundings the first-order sum does not see (libm's sin and cos within
one ulp, the constants folded in double then rounded once)."""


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


def voltage_rounding_bound(
    kind: LawKind,
    robot: RobotParams,
    gains: Gains,
    inputs: tuple[Array, Array, Array, Array],
    epsilon: float,
) -> Array:
    r"""Per sample and wheel, a bound of the rounding error of the law's voltages, V.

    .. math:: b = c \, \varepsilon \left( \sum_j
       \left|\frac{\partial U_C}{\partial z_j}\right| |z_j| + V_{max} \right)

    over every input ``z_j`` of the parametric law (``x``, pose, velocity, reference)
    and every parameter (gains, robot, the entries ``B_w^+`` is built from): the
    first-order error of evaluating the law with each value perturbed by a relative
    ``epsilon`` (the unit roundoff of the C type, ``numpy.finfo(...).eps``). A product
    ``k z`` contributes ``|k z|`` through both factors, so the bound grows with the
    operands that cancel in the sum (large ``|B_w^+|`` entries, large gains), which a
    constant limit does not. ``V_max`` bounds the rounding of the clamp itself;
    ``c`` is :data:`ROUNDING_FACTOR`. A wrong sign or constant changes ``U_C`` by the
    size of a term, orders of magnitude above ``b``.

    Parameters
    ----------
    kind : LawKind
    robot, gains : RobotParams, Gains
        The exported design (the law's parameter vector, :func:`laws.law_parameters`).
    inputs : tuple of arrays
        ``(x, pose, velocity, ref)``, one row per sample.
    epsilon : float
        Unit roundoff of the arithmetic.

    Returns
    -------
    ndarray, shape (n, n_wheels)
    """
    import casadi as ca

    function = laws.parametric_law_function(kind, robot.wheel_angles)
    symbols = [ca.SX.sym(name, function.size1_in(i)) for i, name in enumerate(function.name_in())]
    voltage = function.call(symbols)[0]
    z = ca.vertcat(*symbols)
    jacobian = ca.Function("rounding_jacobian", symbols, [ca.jacobian(voltage, z)])
    n = len(inputs[1])
    p = np.asarray(laws.law_parameters(robot, gains), dtype=float)
    columns = [np.asarray(a, dtype=float).T for a in inputs] + [np.tile(p[:, None], (1, n))]
    # Mapped over the samples: (n_wheels, n * n_z), sample by sample.
    blocks = np.asarray(jacobian.map(n)(*columns)).reshape(voltage.numel(), n, z.numel())
    magnitude = np.abs(np.vstack(columns)).T  # (n, n_z)
    # A value of 0 is exact and adds nothing, whatever its derivative (d/dPhi at Phi = 0,
    # the sgn law, is not finite).
    terms = np.where(magnitude > 0.0, np.abs(blocks) * magnitude, 0.0)
    kappa = terms.sum(axis=2).T
    return ROUNDING_FACTOR * epsilon * (kappa + robot.voltage_limit)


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
    epsilon = float(np.finfo(compiled.dtype).eps)
    bound = voltage_rounding_bound(
        spec.kind, spec.robot, spec.gains, (x, pose, velocity, ref), epsilon
    )
    error = np.abs(c_voltage - output.voltage)
    checks = [
        # The worst sample's bound over all; then each sample against its own bound.
        Check(
            f"b2b step voltage / V_max ({samples} inputs)",
            float(np.max(error)) / v_max,
            float(np.max(bound)) / v_max,
        ),
        Check(
            "step voltage error / its rounding bound, worst input",
            float(np.max(error / bound)),
            1.0,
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
