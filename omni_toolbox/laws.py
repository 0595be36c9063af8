"""The control laws, defined once as CasADi SX functions (eqs. (35)-(37), (47)-(52)).

The same symbolic definition serves the Python controllers
(:mod:`omni_toolbox.control`), the compiled closed-loop simulator
(:mod:`omni_toolbox.simulate`) and the C export (``omni_toolbox.codegen``).

Functions built here
--------------------
``law_function(kind, robot, gains, *, smc_lambda=None, anti_windup=True, name=None)``
    Gains and nominal model baked in as constants (the default for export).
    Inputs ``(x, pose, velocity, ref)``, outputs ``(voltage, s, x_next, e, e_dot, U)``.
``parametric_law_function(kind, wheel_angles, *, anti_windup=True, name=None)``
    Same law, gains and nominal model passed at run time. Inputs
    ``(x, pose, velocity, ref, p)``, same outputs. ``p`` has the order
    :data:`LAW_PARAMETERS`; build it with :func:`law_parameters`.
``initial_state_function(kind, robot, gains, *, smc_lambda=None)`` and
``parametric_initial_state_function(kind)``
    The controller state at reset: ``(pose, velocity, ref) -> x0`` (plus ``p``
    for the parametric form). For ISMC it stores the initial error terms so
    that ``s(0) = 0`` (eq. (22)).
``linearisation_function(robot)``
    Eq. (35) alone: ``(theta, velocity, v) -> voltage`` with ``v = P_des'' - U``.
``nominal_acceleration(wheel_angles, theta, velocity, voltage, p)``
    The SX expression ``A_w P_w' + B_w U_C`` of the nominal model (for observers).

All are SX functions with dense column-vector inputs and outputs, straight-line
code (no loops, no branches except ``fmin``/``fmax``), ``cos``/``sin`` of theta
evaluated once; the numbers of instructions are small (ISMC, 3 wheels: about 200).

Signals and orders (all column vectors)
---------------------------------------
* ``kind``: ``"ismc"`` (eqs. (47)-(52)), ``"pid"`` (eqs. (36)-(37)), ``"smc"``
  (classical sliding mode, ``s = e' + lambda e``).
* ``x``: controller state, ``state_names(kind)``; size ``state_size(kind)``:

  - ismc: ``[int_e_x, int_e_y, int_e_theta, s0_x, s0_y, s0_theta]``, 6, with
    ``s0 = K_d e(0) + e'(0)`` the stored initial error terms of eq. (49);
  - pid: ``[int_e_x, int_e_y, int_e_theta]``, 3;
  - smc: no state, size 0.

* ``pose`` (3) ``[x, y, theta]`` and ``velocity`` (3) ``[x', y', theta']``:
  the measured robot state (``conventions.POSE``, ``conventions.VELOCITY``).
* ``ref`` (9): ``[P_des, P_des', P_des'']``, order ``conventions.REFERENCE``.
* ``voltage`` (n): saturated wheel voltages ``U_C`` (V), wheel order of ``robot.wheel_angles``.
* ``s`` (3): the sliding variable (ismc: eq. (49); smc: ``e' + lambda e``);
  for pid the integral of the error ``int e`` (what the CSV logs in its s columns).
* ``x_next``: controller state at the next sample (integral updated at ``T_s``).
* ``e`` (3) ``= P_des - P_w`` (eq. (30)), ``e_dot`` (3) ``= P_des' - P_w'``,
  ``U`` (3): the commanded outer-loop acceleration of eq. (33) before saturation.

The laws
--------
* PD nominal part, eq. (47): ``U_0 = -K_p e - K_d e'``.
* ISMC, eqs. (49), (52): ``s = e' + K_d e + K_p int e - s0`` and
  ``U = U_0 - rho sat(s / Phi)``; ``Phi = 0`` gives ``sgn`` (eq. (50)), because
  ``sat(s / max(Phi, DBL_MIN))`` equals ``sgn(s)`` then.
* PID, eq. (36): ``U = -K_p e - K_d e' - K_i int e``.
* Classical SMC: ``s = e' + lambda e``, ``U = -lambda e' - rho sat(s / Phi)``
  (equivalent control of ``s' = U + lambda e'`` plus the same switching term).
  It has a reaching phase from ``s(0) = e'(0) + lambda e(0)``.
* Feedback linearisation, eq. (35), with the **nominal** parameters:
  ``U_C = B_w^+ (P_des'' - A_w P_w' - U)``. Any layout is handled by
  ``B_w^+ = B_w^T (B_w B_w^T)^{-1} = (1/g_f) C D^{-1} R(theta)^T diag(M_t, M_t, I_z)``
  with the constant ``C = B_c^T (B_c B_c^T)^{-1}`` (``B_c = B_k`` with ``L = 1``)
  and ``D = diag(1, 1, L)``; for three wheels it is ``B_w^{-1}``. Row ``k`` is
  ``[cos(theta + d_k)/(3 b_1), sin(theta + d_k)/(3 b_1), 1/(3 b_2)]`` in the
  symmetric case (``docs/paper_equations.md``): only ``cos(theta)`` and ``sin(theta)`` are
  evaluated, once. ``A_w = diag(a_1, a_1, a_2)`` is constant for symmetric
  layouts and ``-g_d H D R G_c R^T D`` otherwise.
* Saturation: every wheel voltage is clipped to ``[-V_max, V_max]`` (the drive
  limits each wheel independently).
* Anti-windup (back-calculation; documented here, tested in ``test_laws.py``).
  The acceleration the saturated voltages actually produce on the nominal model
  is ``U_ach = U - B_w (U_C,sat - U_C)``. The integral is updated at ``T_s`` by
  forward Euler, ``int e_{k+1} = int e_k + T_s (e_k + (U_k - U_ach,k) / K_aw)``:

  - ISMC: ``K_aw = K_p``. Then ``s' = U_1 + d`` holds even while saturated,
    i.e. the surface integrates the control actually applied (eq. (21) with the
    achieved ``u_0``): in the nominal case ``s`` stays 0 and nothing winds up.
  - PID: ``K_aw = K_i T_t`` with the tracking time ``T_t = sqrt(K_d / K_i)``
    (``sqrt(T_i T_d)``, Astrom and Hagglund).

  Without saturation ``U_ach = U`` and the update is the plain integral.

Parameter vector
----------------
:data:`LAW_PARAMETERS` is the one declared order of ``p``: per axis
``kp, kd, rho, phi, kp_pid, ki_pid, kd_pid, lambda`` (x, y, theta each), then
the nominal model ``mass, inertia, body_radius, force_gain, damping_gain,
voltage_limit`` and ``sample_time``. The wheel layout (angles) is structural
and always baked in. ``force_gain = g K_t / (R_w R_a)`` and
``damping_gain = g^2 K_t K_b / (R_a R_w^2)`` are those of
:class:`~omni_toolbox.params.RobotParams`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Final, Literal

import numpy as np
import numpy.typing as npt

from omni_toolbox.conventions import AXES, REFERENCE
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

if TYPE_CHECKING:
    import casadi

__all__ = [
    "GAIN_NAMES",
    "LAW_KINDS",
    "LAW_PARAMETERS",
    "MODEL_NAMES",
    "LawKind",
    "initial_state_function",
    "law_function",
    "law_parameters",
    "linearisation_function",
    "nominal_acceleration",
    "parametric_initial_state_function",
    "parametric_law_function",
    "smc_lambda_default",
    "state_names",
    "state_size",
]

LawKind = Literal["ismc", "pid", "smc"]
LAW_KINDS: Final = ("ismc", "pid", "smc")

GAIN_NAMES: Final = ("kp", "kd", "rho", "phi", "kp_pid", "ki_pid", "kd_pid", "lambda")
"""Per-axis gains in ``p``, each repeated for ``x, y, theta``."""

MODEL_NAMES: Final = (
    "mass",
    "inertia",
    "body_radius",
    "force_gain",
    "damping_gain",
    "voltage_limit",
    "sample_time",
)
"""Nominal model constants and the sample period in ``p``, after the gains."""

LAW_PARAMETERS: Final = tuple(f"{g}_{a}" for g in GAIN_NAMES for a in AXES) + MODEL_NAMES
"""The order of the parameter vector ``p`` of :func:`parametric_law_function`."""

_STATE_NAMES: Final = {
    "ismc": tuple(f"int_e_{a}" for a in AXES) + tuple(f"s0_{a}" for a in AXES),
    "pid": tuple(f"int_e_{a}" for a in AXES),
    "smc": (),
}

# Symmetric layouts have B_c B_c^T = diag(3/2 n/3, ...); below this the x-y block is
# treated as exactly scalar, so A_w is a constant diagonal matrix (docs/paper_equations.md).
_SYMMETRY_TOLERANCE = 1e-12


def _check_kind(kind: str) -> None:
    if kind not in LAW_KINDS:
        raise ParameterError(f"controller must be one of {', '.join(LAW_KINDS)}, got {kind!r}")


def state_names(kind: LawKind) -> tuple[str, ...]:
    """Names of the controller state ``x`` of law ``kind`` (module docstring)."""
    _check_kind(kind)
    return _STATE_NAMES[kind]


def state_size(kind: LawKind) -> int:
    """Size of the controller state ``x`` of law ``kind``."""
    return len(state_names(kind))


def smc_lambda_default(gains: Gains) -> tuple[float, float, float]:
    """Default classical-SMC surface slope: ``lambda = sqrt(K_p)`` (= omega_n of the PD), 1/s."""
    return tuple(math.sqrt(k) for k in gains.column("kp"))  # type: ignore[return-value]


def law_parameters(
    robot: RobotParams,
    gains: Gains,
    *,
    smc_lambda: Sequence[float] | None = None,
) -> npt.NDArray[np.float64]:
    """The parameter vector ``p`` in the order :data:`LAW_PARAMETERS`.

    Parameters
    ----------
    robot : RobotParams
        The **nominal** robot the controller believes in.
    gains : Gains
        Gains and sample time.
    smc_lambda : sequence of 3 floats, optional
        Classical-SMC slope per axis, 1/s; default :func:`smc_lambda_default`.
    """
    lam = smc_lambda_default(gains) if smc_lambda is None else tuple(float(v) for v in smc_lambda)
    if len(lam) != 3 or not all(math.isfinite(v) and v > 0 for v in lam):
        raise ParameterError(f"smc_lambda must be 3 finite numbers > 0 (1/s), got {lam!r}")
    columns = {name: gains.column(name) for name in GAIN_NAMES if name != "lambda"}
    columns["lambda"] = lam
    values = [v for name in GAIN_NAMES for v in columns[name]]
    values += [
        robot.mass,
        robot.inertia,
        robot.body_radius,
        robot.force_gain,
        robot.damping_gain,
        robot.voltage_limit,
        gains.sample_time,
    ]
    return np.array(values, dtype=float)


# -- structure of the wheel layout --------------------------------------------------------


def _layout(wheel_angles: Sequence[float]) -> tuple[npt.NDArray[np.float64], bool]:
    """``C = B_c^T (B_c B_c^T)^{-1}`` (n x 3) and whether ``B_c B_c^T`` has a scalar x-y block."""
    angles = np.asarray(wheel_angles, dtype=float)
    b_c = np.vstack([np.cos(angles), np.sin(angles), np.ones_like(angles)])
    gram = b_c @ b_c.T
    symmetric = bool(
        abs(gram[0, 1]) < _SYMMETRY_TOLERANCE
        and abs(gram[0, 2]) < _SYMMETRY_TOLERANCE
        and abs(gram[1, 2]) < _SYMMETRY_TOLERANCE
        and abs(gram[0, 0] - gram[1, 1]) < _SYMMETRY_TOLERANCE
    )
    return np.linalg.solve(gram, b_c).T, symmetric


def _gram(wheel_angles: Sequence[float]) -> npt.NDArray[np.float64]:
    angles = np.asarray(wheel_angles, dtype=float)
    b_c = np.vstack([np.cos(angles), np.sin(angles), np.ones_like(angles)])
    return b_c @ b_c.T


class _Model:
    """Nominal model pieces of eq. (9) as SX, sharing one ``cos``/``sin`` of theta."""

    def __init__(self, wheel_angles: Sequence[float], theta: casadi.SX, m: dict[str, Any]):
        import casadi as ca

        self.ca = ca
        self.allocation, self.symmetric = _layout(wheel_angles)
        self.gram = _gram(wheel_angles)
        self.wheel_angles = np.asarray(wheel_angles, dtype=float)
        self.c, self.s = ca.cos(theta), ca.sin(theta)
        self.m = m

    def damping(self, velocity: casadi.SX) -> casadi.SX:
        """``A_w P_w'`` of eq. (9) with the nominal parameters."""
        ca, m = self.ca, self.m
        mass, inertia, arm, g_d = m["mass"], m["inertia"], m["body_radius"], m["damping_gain"]
        if self.symmetric:
            # A_w = diag(a_1, a_1, a_2): a_1 = -g_d G_xx / M, a_2 = -g_d G_zz L^2 / I (eq. (9)).
            a_1 = -g_d * float(self.gram[0, 0]) / mass
            a_2 = -g_d * float(self.gram[2, 2]) * arm**2 / inertia
            return ca.vertcat(a_1 * velocity[0], a_1 * velocity[1], a_2 * velocity[2])
        # General layout: -g_d H D R G_c R^T D v (D commutes with R).
        c, s = self.c, self.s
        w = ca.vertcat(velocity[0], velocity[1], arm * velocity[2])
        body = ca.vertcat(c * w[0] + s * w[1], -s * w[0] + c * w[1], w[2])
        body = ca.mtimes(ca.DM(self.gram), body)
        world = ca.vertcat(c * body[0] - s * body[1], s * body[0] + c * body[1], arm * body[2])
        return ca.vertcat(-g_d * world[0] / mass, -g_d * world[1] / mass, -g_d * world[2] / inertia)

    def allocate(self, acceleration: casadi.SX) -> casadi.SX:
        """``B_w^+ a``: eq. (35)'s inverse, 2 trig calls for any layout."""
        ca, m = self.ca, self.m
        c, s = self.c, self.s
        scale = 1.0 / m["force_gain"]
        w_x = m["mass"] * acceleration[0]
        w_y = m["mass"] * acceleration[1]
        body = [
            c * w_x + s * w_y,
            -s * w_x + c * w_y,
            m["inertia"] * acceleration[2] / m["body_radius"],
        ]
        rows = []
        for row in self.allocation:
            terms = [float(k) * b for k, b in zip(row, body, strict=True) if abs(k) > 1e-15]
            rows.append(scale * sum(terms[1:], terms[0]))
        return ca.vertcat(*rows)

    def forward(self, voltage: casadi.SX) -> casadi.SX:
        """``B_w U_C`` of eq. (9) with the nominal parameters."""
        ca, m = self.ca, self.m
        c, s = self.c, self.s
        g_f = m["force_gain"]
        f_x = sum(float(np.cos(d)) * voltage[i] for i, d in enumerate(self.wheel_angles))
        f_y = sum(float(np.sin(d)) * voltage[i] for i, d in enumerate(self.wheel_angles))
        f_m = sum(voltage[i] for i in range(len(self.wheel_angles)))
        return ca.vertcat(
            g_f * (c * f_x - s * f_y) / m["mass"],
            g_f * (s * f_x + c * f_y) / m["mass"],
            g_f * m["body_radius"] * f_m / m["inertia"],
        )


def _sat(value: casadi.SX) -> casadi.SX:
    import casadi as ca

    return ca.fmin(ca.fmax(value, -1.0), 1.0)


def _switching(s: casadi.SX, rho: casadi.SX, phi: casadi.SX) -> casadi.SX:
    """``rho sat(s / Phi)`` of eq. (52); ``sgn(s)`` (eq. (50)) when ``Phi = 0``."""
    import casadi as ca

    return rho * _sat(s / ca.fmax(phi, np.finfo(float).tiny))


def _split(p: casadi.SX) -> tuple[dict[str, casadi.SX], dict[str, casadi.SX]]:
    gains = {name: p[3 * i : 3 * i + 3] for i, name in enumerate(GAIN_NAMES)}
    offset = 3 * len(GAIN_NAMES)
    model = {name: p[offset + i] for i, name in enumerate(MODEL_NAMES)}
    return gains, model


def _expressions(
    kind: LawKind,
    wheel_angles: Sequence[float],
    x: casadi.SX,
    pose: casadi.SX,
    velocity: casadi.SX,
    ref: casadi.SX,
    p: casadi.SX,
    anti_windup: bool,
) -> list[casadi.SX]:
    import casadi as ca

    g, m = _split(p)
    e = ref[0:3] - pose  # eq. (30)
    e_dot = ref[3:6] - velocity
    if kind == "ismc":
        s = e_dot + g["kd"] * e + g["kp"] * x[0:3] - x[3:6]  # eq. (49)
        u = -g["kp"] * e - g["kd"] * e_dot - _switching(s, g["rho"], g["phi"])  # eq. (52)
        k_aw = g["kp"]
    elif kind == "pid":
        s = x[0:3]
        u = -g["kp_pid"] * e - g["kd_pid"] * e_dot - g["ki_pid"] * x[0:3]  # eq. (36)
        k_aw = g["ki_pid"] * ca.sqrt(g["kd_pid"] / g["ki_pid"])
    else:
        s = e_dot + g["lambda"] * e
        u = -g["lambda"] * e_dot - _switching(s, g["rho"], g["phi"])
        k_aw = g["lambda"]  # unused: classical SMC has no integral state
    model = _Model(wheel_angles, pose[2], m)
    command = model.allocate(ref[6:9] - model.damping(velocity) - u)  # eq. (35)
    limit = m["voltage_limit"]
    voltage = ca.fmin(ca.fmax(command, -limit), limit)
    if kind == "smc":
        x_next = x
    else:
        integrand = e
        if anti_windup:
            # U - U_ach = B_w (U_C,sat - U_C): the acceleration the clipping removed.
            integrand = e + model.forward(voltage - command) / k_aw
        x_next = ca.vertcat(x[0:3] + m["sample_time"] * integrand, x[3:])
    # One evaluation of each common subexpression (e.g. the clipped voltages).
    return list(ca.cse([voltage, s, x_next, e, e_dot, u]))


_OUTPUTS = ["voltage", "s", "x_next", "e", "e_dot", "U"]


def parametric_law_function(
    kind: LawKind,
    wheel_angles: Sequence[float],
    *,
    anti_windup: bool = True,
    name: str | None = None,
) -> casadi.Function:
    """Law ``kind`` with gains and nominal model in ``p`` (:data:`LAW_PARAMETERS`).

    ``(x, pose, velocity, ref, p) -> (voltage, s, x_next, e, e_dot, U)``; see the
    module docstring for the orders. ``wheel_angles`` (rad) is baked in.
    """
    import casadi as ca

    _check_kind(kind)
    n_state = state_size(kind)
    x = ca.SX.sym("x", n_state)
    pose, velocity = ca.SX.sym("pose", 3), ca.SX.sym("velocity", 3)
    ref, p = ca.SX.sym("ref", len(REFERENCE)), ca.SX.sym("p", len(LAW_PARAMETERS))
    outputs = _expressions(kind, wheel_angles, x, pose, velocity, ref, p, anti_windup)
    return ca.Function(
        name or f"{kind}_law",
        [x, pose, velocity, ref, p],
        outputs,
        ["x", "pose", "velocity", "ref", "p"],
        _OUTPUTS,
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

    ``(x, pose, velocity, ref) -> (voltage, s, x_next, e, e_dot, U)``; see the
    module docstring. This is the form to export to C.
    """
    import casadi as ca

    general = parametric_law_function(kind, robot.wheel_angles, anti_windup=anti_windup)
    p = ca.DM(law_parameters(robot, gains, smc_lambda=smc_lambda))
    symbols = [ca.SX.sym(n, general.size1_in(i)) for i, n in enumerate(general.name_in()[:4])]
    # Calling the SX function on SX symbols with numeric p expands it inline and
    # folds the constants: straight-line code with literals.
    outputs = general.call([*symbols, p])
    return ca.Function(
        name or f"{kind}_law", symbols, outputs, ["x", "pose", "velocity", "ref"], _OUTPUTS
    )


def _initial_expressions(
    kind: LawKind, pose: casadi.SX, velocity: casadi.SX, ref: casadi.SX, p: casadi.SX
) -> casadi.SX:
    import casadi as ca

    g, _ = _split(p)
    if kind == "ismc":
        # Eq. (22): s(0) = 0 needs s0 = K_d e(0) + e'(0), with int e(0) = 0.
        return ca.vertcat(ca.SX.zeros(3), g["kd"] * (ref[0:3] - pose) + ref[3:6] - velocity)
    return ca.SX.zeros(state_size(kind))


def parametric_initial_state_function(kind: LawKind) -> casadi.Function:
    """``(pose, velocity, ref, p) -> x0``: the controller state at reset (eq. (22) for ISMC)."""
    import casadi as ca

    _check_kind(kind)
    pose, velocity = ca.SX.sym("pose", 3), ca.SX.sym("velocity", 3)
    ref, p = ca.SX.sym("ref", len(REFERENCE)), ca.SX.sym("p", len(LAW_PARAMETERS))
    x0 = _initial_expressions(kind, pose, velocity, ref, p)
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
    pose, velocity = ca.SX.sym("pose", 3), ca.SX.sym("velocity", 3)
    ref = ca.SX.sym("ref", len(REFERENCE))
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
        "mass": robot.mass,
        "inertia": robot.inertia,
        "body_radius": robot.body_radius,
        "force_gain": robot.force_gain,
        "damping_gain": robot.damping_gain,
    }
    model = _Model(robot.wheel_angles, theta, m)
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

    ``p`` is the law parameter vector (:data:`LAW_PARAMETERS`); used by the
    model-based velocity observer of :mod:`omni_toolbox.sensing`.
    """
    _, m = _split(p)
    model = _Model(wheel_angles, theta, m)
    return model.damping(velocity) + model.forward(voltage)
