"""The one bridge from identification to the simulator: eq. (9), RK4, encoders and loads.

Everything :mod:`omni_toolbox.identify` needs from the rest of the runtime is
imported here and nowhere else, so a move of the plant or the sensing model
touches this module only:

* the CasADi plant of eq. (9) with loads and rim friction
  (:mod:`omni_toolbox.plant`: its derivative and its RK4 sample, its parameter
  order) and the one RK4 (:func:`omni_toolbox.integrate.rk4_step`);
* the encoder quantisation of :mod:`omni_toolbox.sensing`;
* the disturbance vector of :mod:`omni_toolbox.disturbances`;
* the compiled time loop of :mod:`omni_toolbox.compiled`.

Two discrete-time models are built on that plant, both with the voltage held
over each sample (ZOH) and one classical RK4 step per sample:

* :func:`simulate_open_loop`: the true robot of a ``RobotParams`` with any
  disturbances, for ``play`` and the travel prediction of ``excite``;
* :func:`sensitivity_stepper`: the grey-box model of the fit, in terms of the
  identifiable groups, with its forward sensitivities (the Jacobian of every
  simulated wheel angle with respect to the initial velocity and the groups),
  compiled to C so a whole log and its Jacobian cost one pass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, Final

import numpy as np
import numpy.typing as npt

from omni_toolbox.compiled import Stepper, compile_stepper
from omni_toolbox.disturbances import (
    DISTURBANCE_PARAMETERS,
    Disturbance,
    WheelFriction,
    disturbance_parameters,
)
from omni_toolbox.integrate import rk4_step
from omni_toolbox.params import RobotParams
from omni_toolbox.plant import (
    PLANT_PARAMETERS,
    derivative_function,
    plant_parameters,
    step_function,
)
from omni_toolbox.sensing import EncoderSensing, measure_expression, sensing_parameters

if TYPE_CHECKING:
    import casadi

__all__ = [
    "COULOMB_START",
    "FRICTION_SPEED",
    "GROUP_PARAMETERS",
    "N_INITIAL",
    "Disturbance",
    "encoder_counts",
    "sensitivity_stepper",
    "simulate_open_loop",
]

Array = npt.NDArray[np.float64]

FRICTION_SPEED: Final = WheelFriction().speed
"""Rim speed of the smooth Coulomb model ``tanh(v / speed)``, m/s: the simulator's default."""

GROUP_PARAMETERS: Final = (
    "log_force_over_mass",
    "log_force_over_inertia",
    "log_back_emf",
    "log_friction_speed",
)
"""The first entries of the model parameter vector: ``ln(g/M_t)``, ``ln(g L/I_z)``,
``ln(K_b N / R_w)`` and the log of the Coulomb model's rim speed ``ln(speed / (m/s))``;
the Coulomb friction of each wheel in volts follows (from :data:`COULOMB_START`)."""

COULOMB_START: Final = len(GROUP_PARAMETERS)
"""Index of the first wheel's Coulomb friction (V) in the model parameter vector."""

N_INITIAL: Final = 3
"""Initial body velocity ``[v_x, v_y, omega]`` (m/s, m/s, rad/s): estimated per log."""

_LARGE_VOLTAGE: Final = 1e9  # the model clips at the robot's limit itself


@lru_cache(maxsize=8)
def _open_loop_stepper(wheel_angles: tuple[float, ...]) -> Stepper:
    """Compiled ``step(x, [t, h, u], [p_plant, p_dist]) -> (x_next, x)``: RK4 of eq. (9), ZOH."""
    import casadi as ca

    n = len(wheel_angles)
    plant_step = step_function(wheel_angles)
    n_plant = len(PLANT_PARAMETERS)
    x = ca.SX.sym("x", 6 + n)
    w = ca.SX.sym("w", 2 + n)
    p = ca.SX.sym("p", n_plant + len(DISTURBANCE_PARAMETERS))
    x_next = plant_step(x, w[2:], w[0], w[1], p[:n_plant], p[n_plant:])
    step = ca.Function(
        f"omni_open_loop_{n}", [x, w, p], [x_next, x], ["X", "u", "p"], ["X_next", "y"]
    )
    return compile_stepper(step)


def simulate_open_loop(
    robot: RobotParams,
    t: Array,
    voltage: Array,
    *,
    disturbances: Sequence[Disturbance] = (),
    initial_state: Array | None = None,
) -> Array:
    """The true plant state ``[P_w, P_w', phi]`` at each ``t_k`` under ZOH voltages.

    Eq. (9) with the loads and rim friction of ``disturbances``, the voltage
    ``voltage[k]`` held over ``[t_k, t_{k+1})`` and clipped at the robot's
    limit, one RK4 step per sample (compiled CasADi C, no Python loop).

    Parameters
    ----------
    robot : RobotParams
        The true robot.
    t : ndarray, shape (N,)
        Sample times, s, increasing.
    voltage : ndarray, shape (N, n)
        Wheel voltages, V.
    disturbances : sequence of Disturbance
    initial_state : ndarray, shape (6 + n,), optional
        Default: at rest at the origin, wheel angles 0.

    Returns
    -------
    ndarray, shape (N, 6 + n)
        Row ``k`` is the state at ``t_k`` (row 0 the initial state).
    """
    n = robot.n_wheels
    steps = len(t)
    x0 = np.zeros(6 + n) if initial_state is None else np.asarray(initial_state, dtype=float)
    if steps < 2:
        return x0[None, :].copy()
    h = np.append(np.diff(t), 0.0)  # the last step is not taken
    inputs = np.column_stack([t, h, voltage])
    params = np.concatenate([plant_parameters(robot), disturbance_parameters(disturbances)])
    _, states = _open_loop_stepper(tuple(robot.wheel_angles)).run(
        x0[None, :], inputs, params[None, :], threads=1
    )
    return np.asarray(states[0])


@lru_cache(maxsize=8)
def _quantiser(wheel_angles: tuple[float, ...]) -> casadi.Function:
    """The encoder of :mod:`omni_toolbox.sensing`: wheel angles -> measured angles (rad)."""
    import casadi as ca

    n = len(wheel_angles)
    sensing = EncoderSensing()
    size = 2 * n + 9
    state = ca.SX.sym("state", size)
    angle = ca.SX.sym("phi", n)
    p_sense = ca.SX.sym("p_sense", 7)
    zeros3 = ca.SX.zeros(3)
    _, _, next_state = measure_expression(
        sensing, wheel_angles, state, zeros3, zeros3, angle, p_sense, None
    )
    return ca.Function("encoder", [angle, state, p_sense], [next_state[0:n]])


def encoder_counts(robot: RobotParams, wheel_angle: Array) -> npt.NDArray[np.int64]:
    """Cumulative x4-decoded counts of each wheel, ``(N, n)``, as the simulator's encoder reads.

    ``wheel_angle`` (rad, ``(N, n)``) is quantised by the encoder model of
    :mod:`omni_toolbox.sensing` (``4 * encoder_ppr`` counts per wheel turn).
    """
    n = robot.n_wheels
    encoder = _quantiser(tuple(robot.wheel_angles))
    p_sense = sensing_parameters(EncoderSensing(), robot, 1.0)
    batch = encoder.map(wheel_angle.shape[0])
    measured = np.asarray(
        batch(wheel_angle.T, np.zeros((2 * n + 9, wheel_angle.shape[0])), p_sense)
    ).T
    quantum = 2.0 * math.pi / robot.counts_per_wheel_turn
    return np.rint(measured / quantum).astype(np.int64)


def _model_derivative(
    wheel_angles: tuple[float, ...],
    state: casadi.SX,
    voltage: casadi.SX,
    beta: casadi.SX,
    constants: casadi.SX,
) -> casadi.SX:
    """Eq. (9) in the groups: unit mass, force gain ``g/M_t``, damping ``(g/M_t) K_b N/R_w``.

    With ``M_t = 1`` and ``g -> g/M_t`` the translation is exact; the yaw inertia
    ``L (g/M_t) / (g L/I_z)`` makes the rotation exact too. Coulomb friction of
    wheel ``i`` is a voltage ``e_i tanh(v_i / speed)`` (``e_i = F_i / g``; the
    width ``speed`` is a parameter too)
    subtracted after the drive's clipping, because the traction is
    ``g (u - kb v - e tanh(v/speed))`` at each rim.
    """
    import casadi as ca

    n = len(wheel_angles)
    plant = derivative_function(wheel_angles)
    arm, radius, limit = (constants[i] for i in range(3))
    over_mass, over_inertia, back_emf, speed = (ca.exp(beta[i]) for i in range(4))
    coulomb = beta[COULOMB_START : COULOMB_START + n]
    p_plant = ca.vertcat(
        1.0, arm * over_mass / over_inertia, arm, radius, over_mass, over_mass * back_emf,
        _LARGE_VOLTAGE,
    )  # fmt: skip
    p_dist = disturbance_parameters(())
    rim = radius * plant(state, ca.SX.zeros(n), 0.0, p_plant, p_dist)[6:]
    applied = ca.fmin(ca.fmax(voltage, -limit), limit)
    return plant(state, applied - coulomb * ca.tanh(rim / speed), 0.0, p_plant, p_dist)


@lru_cache(maxsize=8)
def _sensitivity_step(wheel_angles: tuple[float, ...]) -> casadi.Function:
    import casadi as ca

    n = len(wheel_angles)
    n_state = 6 + n
    n_beta = COULOMB_START + n
    n_theta = N_INITIAL + n_beta
    x = ca.SX.sym("x", n_state)
    sens = ca.SX.sym("S", n_state, n_theta)
    u = ca.SX.sym("u", n)
    p = ca.SX.sym("p", n_beta + 4)
    beta, constants, h = p[0:n_beta], p[n_beta : n_beta + 3], p[n_beta + 3]

    def derivative(state: casadi.SX, _: casadi.SX) -> casadi.SX:
        return _model_derivative(wheel_angles, state, u, beta, constants)

    x_next = rk4_step(derivative, x, 0.0, h)
    # Forward sensitivities: S_{k+1} = (dF/dx) S_k + [0, dF/dbeta].
    s_next = ca.mtimes(ca.jacobian(x_next, x), sens) + ca.horzcat(
        ca.SX.zeros(n_state, N_INITIAL), ca.jacobian(x_next, beta)
    )
    big_x = ca.vertcat(x, ca.vec(sens))
    wheel_speed = derivative(x, ca.SX(0.0))[6:]  # kinematic: it does not depend on u or beta
    y = ca.vertcat(x[0:3], x[6:], wheel_speed, ca.vec(sens[6:, :]))
    outputs = ca.cse([ca.vertcat(x_next, ca.vec(s_next)), y])
    return ca.Function(
        f"omni_identify_{n}", [big_x, u, p], outputs, ["X", "u", "p"], ["X_next", "y"]
    )


def sensitivity_stepper(wheel_angles: Sequence[float]) -> Stepper:
    """The compiled grey-box model with forward sensitivities, for a wheel layout.

    ``run(X0, inputs, params)`` with

    * ``X0 = [x (6 + n), vec(S) ((6 + n) x (3 + 4 + n), column-major)]``,
      ``x = [P_w, P_w', phi]`` and ``S = dx/dtheta``,
      ``theta = [v_0 (3), beta (4 + n)]``;
    * ``inputs`` the voltages ``(B, N, n)`` (ZOH);
    * ``params = [beta (4 + n), L, R_w, voltage_limit, T_s]``,
      ``beta = [ln(g/M_t), ln(g L/I_z), ln(K_b N/R_w), ln(speed), e_1..e_n (V)]``;

    logs ``y = [pose (3), phi (n), phi' (n), vec(dphi/dtheta) (n x (7 + n), column-major)]``
    at each sample before its step (``phi'`` the wheel speeds, rad/s).
    """
    return _sensitivity_stepper(tuple(float(a) for a in wheel_angles))


@lru_cache(maxsize=8)
def _sensitivity_stepper(wheel_angles: tuple[float, ...]) -> Stepper:
    return compile_stepper(_sensitivity_step(wheel_angles))
