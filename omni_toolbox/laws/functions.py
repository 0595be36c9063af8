"""The control laws as CasADi functions: parametric, baked, reset and eq. (35) alone.

All are SX functions with dense column-vector inputs and outputs and
straight-line code (no loops or branches: ``fmin``/``fmax``, and for the heading
wrap one ``ceil`` and two comparisons worth 0 or 1); the
signal orders are those of :mod:`omni_toolbox.laws`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from omni_toolbox.gains import Gains
from omni_toolbox.laws.expressions import initial_expressions, law_expressions
from omni_toolbox.laws.parameters import LawKind, check_kind, law_parameters, state_size
from omni_toolbox.params import RobotParams
from omni_toolbox.plant import Dynamics
from omni_toolbox.signals import LAW_PARAMETER_LAYOUT, REFERENCE_LAYOUT

if TYPE_CHECKING:
    import casadi

__all__ = [
    "LAW_OUTPUTS",
    "initial_state_function",
    "law_function",
    "linearisation_function",
    "nominal_acceleration",
    "parametric_initial_state_function",
    "parametric_law_function",
]

LAW_OUTPUTS = ("voltage", "s", "x_next", "e", "e_dot", "U")
"""Output names of the law functions, in order."""


def _signal_symbols() -> tuple[casadi.SX, casadi.SX, casadi.SX, casadi.SX]:
    import casadi as ca

    return (
        ca.SX.sym("pose", 3),
        ca.SX.sym("velocity", 3),
        ca.SX.sym("ref", REFERENCE_LAYOUT.size),
        ca.SX.sym("p", LAW_PARAMETER_LAYOUT.size),
    )


def parametric_law_function(
    kind: LawKind,
    wheel_angles: Sequence[float],
    *,
    anti_windup: bool = True,
    name: str | None = None,
) -> casadi.Function:
    """Law ``kind`` with gains and nominal model in ``p`` (``LAW_PARAMETERS``).

    ``(x, pose, velocity, ref, p) -> (voltage, s, x_next, e, e_dot, U)``; see
    :mod:`omni_toolbox.laws` for the orders. ``wheel_angles`` (rad) is baked in.
    """
    import casadi as ca

    check_kind(kind)
    x = ca.SX.sym("x", state_size(kind))
    pose, velocity, ref, p = _signal_symbols()
    outputs = law_expressions(
        kind, wheel_angles, x, pose, velocity, ref, p, anti_windup=anti_windup
    )
    return ca.Function(
        name or f"{kind}_law",
        [x, pose, velocity, ref, p],
        outputs,
        ["x", "pose", "velocity", "ref", "p"],
        list(LAW_OUTPUTS),
    )


def law_function(
    kind: LawKind,
    robot: RobotParams,
    gains: Gains,
    *,
    smc_lambda: Sequence[float] | None = None,
    anti_windup: bool = True,
    name: str | None = None,
) -> casadi.Function:
    """Law ``kind`` with the gains and the nominal ``robot`` baked in as constants.

    ``(x, pose, velocity, ref) -> (voltage, s, x_next, e, e_dot, U)``; see
    :mod:`omni_toolbox.laws`. This is the form to export to C.
    """
    import casadi as ca

    general = parametric_law_function(kind, robot.wheel_angles, anti_windup=anti_windup)
    p = ca.DM(law_parameters(robot, gains, smc_lambda=smc_lambda))
    symbols = [ca.SX.sym(n, general.size1_in(i)) for i, n in enumerate(general.name_in()[:4])]
    # Calling the SX function on SX symbols with numeric p expands it inline and
    # folds the constants: straight-line code with literals.
    outputs = general.call([*symbols, p])
    return ca.Function(
        name or f"{kind}_law",
        symbols,
        outputs,
        ["x", "pose", "velocity", "ref"],
        list(LAW_OUTPUTS),
    )


def parametric_initial_state_function(kind: LawKind) -> casadi.Function:
    """``(pose, velocity, ref, p) -> x0``: the controller state at reset (eq. (22) for ISMC)."""
    import casadi as ca

    check_kind(kind)
    pose, velocity, ref, p = _signal_symbols()
    x0 = initial_expressions(kind, pose, velocity, ref, p)
    return ca.Function(
        f"{kind}_init", [pose, velocity, ref, p], [x0], ["pose", "velocity", "ref", "p"], ["x0"]
    )


def initial_state_function(
    kind: LawKind, robot: RobotParams, gains: Gains, *, smc_lambda: Sequence[float] | None = None
) -> casadi.Function:
    """``(pose, velocity, ref) -> x0`` with gains baked in (eq. (22) for ISMC)."""
    import casadi as ca

    general = parametric_initial_state_function(kind)
    p = ca.DM(law_parameters(robot, gains, smc_lambda=smc_lambda))
    pose, velocity, ref, _ = _signal_symbols()
    x0 = general(pose, velocity, ref, p)
    return ca.Function(
        f"{kind}_init", [pose, velocity, ref], [x0], ["pose", "velocity", "ref"], ["x0"]
    )


def linearisation_function(robot: RobotParams) -> casadi.Function:
    """Eq. (35) alone: ``(theta, velocity, v) -> B_w^+(theta) (v - A_w P_w')`` in V, no saturation.

    ``v = P_des'' - U`` (m/s^2, m/s^2, rad/s^2); nominal ``robot`` baked in.
    """
    import casadi as ca

    theta, velocity, v = ca.SX.sym("theta"), ca.SX.sym("velocity", 3), ca.SX.sym("v", 3)
    m = {
        name: getattr(robot, name)
        for name in ("mass", "inertia", "body_radius", "force_gain", "damping_gain")
    }
    model = Dynamics(robot.wheel_angles, theta, m)
    voltage = model.allocate(v - model.damping(velocity))
    return ca.Function(
        "linearisation", [theta, velocity, v], [voltage], ["theta", "velocity", "v"], ["voltage"]
    )


def nominal_acceleration(
    wheel_angles: Sequence[float],
    theta: casadi.SX,
    velocity: casadi.SX,
    voltage: casadi.SX,
    p: casadi.SX,
) -> casadi.SX:
    """``A_w P_w' + B_w(theta) U_C`` of eq. (9) with the nominal model in ``p`` (SX).

    ``p`` is the law parameter vector (``LAW_PARAMETERS``); used by the
    model-based velocity observer of :mod:`omni_toolbox.sensing`.
    """
    model = Dynamics(wheel_angles, theta, LAW_PARAMETER_LAYOUT.split(p))
    return model.acceleration(velocity, voltage)
