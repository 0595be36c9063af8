"""The numeric robot model, eqs. (1)-(9) of Kao, Chiou and Ho (ASCC 2011), in NumPy.

Every function is pure and vectorised. ``theta`` may be a float or an array of
any shape ``S``; results then have shape ``S + (rows, cols)``. ``params`` is a
:class:`~omni_toolbox.params.RobotParams` or, for a batch of robots, a
:class:`~omni_toolbox.params.RobotArrays` whose arrays have shape ``(B,)``; the
batch axis then broadcasts against the leading axis of ``theta`` and the state.
No function loops in Python over the batch.

Vector orders are those of :mod:`omni_toolbox.conventions`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Final, NamedTuple

import numpy as np
import numpy.typing as npt

from omni_toolbox.conventions import STATE, wheel_names
from omni_toolbox.exceptions import ParameterError, ParameterTypeError
from omni_toolbox.params import RobotArrays, RobotParams

__all__ = [
    "SYMMETRY_TOLERANCE",
    "Coefficients",
    "acceleration",
    "as_nlsys",
    "coefficients",
    "dynamics_matrices",
    "has_balanced_layout",
    "has_symmetric_layout",
    "input_allocation",
    "inverse_mass_matrix",
    "kinematics_matrix",
    "rotation",
    "state_derivative",
    "wheel_matrix",
    "wheel_speeds",
]

if TYPE_CHECKING:
    import control

Array = npt.NDArray[np.float64]
Robot = RobotParams | RobotArrays


def _real_array(name: str, value: object) -> Array:
    """``value`` as a finite float array, else an error naming the argument ``name``.

    Python and NumPy numbers and arrays of them are accepted; ``None``, strings,
    booleans and non-finite values are not.
    """
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        array = value  # the common case, checked without a copy
    else:
        array = np.asarray(value)
        if array.dtype.kind not in "iuf":
            raise ParameterTypeError(
                f"{name} must be a real number or an array of real numbers, got {value!r} "
                f"(type {type(value).__name__})"
            )
        array = array.astype(float, copy=False)
    # A Python loop is faster than a ufunc for the few numbers of one state.
    small = array.size <= 64
    if not (all(map(math.isfinite, array.ravel().tolist())) if small else np.isfinite(array).all()):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return array


def _as_matrix_scalar(value: float | Array) -> Array:
    """Append two unit axes, so a per-robot constant of shape (B,) scales (B, r, c) matrices."""
    return np.asarray(value, dtype=float)[..., None, None]


def rotation(theta: float | npt.ArrayLike) -> Array:
    """Body-to-world rotation ``R(theta)`` of eq. (4), shape ``S + (3, 3)``.

    ``R = [[c, -s, 0], [s, c, 0], [0, 0, 1]]`` with ``c = cos(theta)``, ``s = sin(theta)``.
    """
    return _rotation(_real_array("theta", theta))


def _rotation(theta: Array) -> Array:
    c, s = np.cos(theta), np.sin(theta)
    zero, one = np.zeros_like(theta), np.ones_like(theta)
    rows = [
        np.stack([c, -s, zero], axis=-1),
        np.stack([s, c, zero], axis=-1),
        np.stack([zero, zero, one], axis=-1),
    ]
    return np.stack(rows, axis=-2)


def wheel_matrix(params: Robot) -> Array:
    """``B_k`` of eq. (3), shape ``(3, n)`` (or ``(B, 3, n)`` for a batch).

    Column ``i`` is wheel ``i``'s drive direction in the body frame and its
    moment arm: ``[cos d_i, sin d_i, L]``. Body force and torque are
    ``[f_x, f_y, M] = B_k f`` (eq. (3)).
    """
    angles = np.asarray(params.wheel_angles, dtype=float)
    arm = np.broadcast_to(np.asarray(params.body_radius, dtype=float)[..., None], angles.shape)
    return np.stack([np.cos(angles), np.sin(angles), arm], axis=-2)


def inverse_mass_matrix(params: Robot) -> Array:
    """``H = diag(1/M_t, 1/M_t, 1/I_z)`` of eq. (1), shape ``(3, 3)`` or ``(B, 3, 3)``."""
    mass = np.asarray(params.mass, dtype=float)
    inertia = np.asarray(params.inertia, dtype=float)
    diagonal = np.stack([1.0 / mass, 1.0 / mass, 1.0 / inertia], axis=-1)
    return diagonal[..., :, None] * np.eye(3)


def _world_wheel_matrix(params: Robot, theta: Array) -> Array:
    """``R(theta) B_k`` for a checked ``theta``: world drive directions and arms (eq. (4))."""
    return _rotation(theta) @ wheel_matrix(params)


def dynamics_matrices(params: Robot, theta: float | npt.ArrayLike) -> tuple[Array, Array]:
    """``A_w`` and ``B_w(theta)`` of eq. (9): ``P_w'' = A_w P_w' + B_w U_C``.

    For any wheel layout and gear ratio ``g``:

    .. math::

        A_w = -\\frac{g^2 K_t K_b}{R_a R_w^2} H R B_k B_k^T R^T, \\qquad
        B_w = \\frac{g K_t}{R_w R_a} H R B_k

    Parameters
    ----------
    params : RobotParams or RobotArrays
        The robot, or a batch of robots.
    theta : float or array_like, shape S
        Heading, rad.

    Returns
    -------
    A_w : ndarray, shape S + (3, 3)
        Velocity damping, 1/s (rows x, y: 1/s; row theta: 1/s).
    B_w : ndarray, shape S + (3, n)
        Input matrix, (m/s^2)/V for x, y and (rad/s^2)/V for theta.
    """
    return _dynamics(params, _real_array("theta", theta))


def _dynamics(params: Robot, theta: Array) -> tuple[Array, Array]:
    """:func:`dynamics_matrices` for a checked ``theta``."""
    world = _world_wheel_matrix(params, theta)
    mass_inverse = inverse_mass_matrix(params)
    input_matrix = _as_matrix_scalar(params.force_gain) * (mass_inverse @ world)
    damping = -_as_matrix_scalar(params.damping_gain) * (
        mass_inverse @ world @ np.swapaxes(world, -1, -2)
    )
    return damping, input_matrix


def kinematics_matrix(params: Robot, theta: float | npt.ArrayLike) -> Array:
    """``T(theta)`` of eq. (5): ``P_w' = T(theta) R_w omega``, shape ``S + (3, n)``.

    ``T`` inverts the rim-speed map ``R_w omega = (R B_k)^T P_w'``. For three
    wheels it is the inverse of ``(R B_k)^T``; for more wheels the
    least-squares (pseudo-) inverse ``(R B_k (R B_k)^T)^{-1} R B_k``.
    """
    world = _world_wheel_matrix(params, _real_array("theta", theta))
    gram = world @ np.swapaxes(world, -1, -2)
    solution: Array = np.linalg.solve(gram, world).astype(np.float64, copy=False)
    return solution


def wheel_speeds(params: Robot, theta: float | npt.ArrayLike, velocity: npt.ArrayLike) -> Array:
    """Wheel angular speeds ``omega`` in rad/s from the world velocity, eq. (5); shape ``S + (n,)``.

    ``omega = (R B_k)^T P_w' / R_w``. These are wheel speeds; the motor turns
    ``gear_ratio`` times faster.
    """
    world = _world_wheel_matrix(params, _real_array("theta", theta))
    rim = np.einsum("...ji,...j->...i", world, _real_array("velocity", velocity))
    return rim / np.asarray(params.wheel_radius, dtype=float)[..., None]


def acceleration(
    params: Robot,
    pose: npt.ArrayLike,
    velocity: npt.ArrayLike,
    voltage: npt.ArrayLike,
    disturbance: npt.ArrayLike | None = None,
) -> Array:
    """World-frame acceleration ``P_w''`` of eq. (9), plus an optional external load.

    .. math:: P_w'' = A_w P_w' + B_w(\\theta) U_C + H [F_x, F_y, M]^T

    Parameters
    ----------
    params : RobotParams or RobotArrays
    pose : array_like, shape (..., 3)
        ``[x, y, theta]`` in m, m, rad.
    velocity : array_like, shape (..., 3)
        ``[x', y', theta']`` in m/s, m/s, rad/s.
    voltage : array_like, shape (..., n)
        Wheel voltages ``U_C``, V.
    disturbance : array_like, shape (..., 3), optional
        World-frame force and torque ``[F_x, F_y, M]`` in N, N, N m (eq. (1)).

    Returns
    -------
    ndarray, shape (..., 3)
    """
    load = None if disturbance is None else _real_array("disturbance", disturbance)
    return _acceleration(
        params,
        _real_array("pose", pose),
        _real_array("velocity", velocity),
        _real_array("voltage", voltage),
        load,
    )


def _acceleration(
    params: Robot, pose: Array, velocity: Array, voltage: Array, load: Array | None
) -> Array:
    """:func:`acceleration` for checked inputs."""
    damping, input_matrix = _dynamics(params, pose[..., 2])
    result = np.einsum("...ij,...j->...i", damping, velocity)
    result = result + np.einsum("...ij,...j->...i", input_matrix, voltage)
    if load is not None:
        result = result + np.einsum("...ij,...j->...i", inverse_mass_matrix(params), load)
    return result


def state_derivative(
    params: Robot,
    state: npt.ArrayLike,
    voltage: npt.ArrayLike,
    disturbance: npt.ArrayLike | None = None,
) -> Array:
    """Time derivative of the plant state ``[P_w, P_w']``, eq. (9); order ``conventions.STATE``."""
    state = _real_array("state", state)
    load = None if disturbance is None else _real_array("disturbance", disturbance)
    pose, velocity = state[..., :3], state[..., 3:]
    accel = _acceleration(params, pose, velocity, _real_array("voltage", voltage), load)
    return np.concatenate([velocity, accel], axis=-1)


def input_allocation(params: Robot, theta: float | npt.ArrayLike) -> Array:
    """Right inverse of ``B_w(theta)`` used by eq. (35), shape ``S + (n, 3)``.

    For three wheels it is ``B_w^{-1}``; for more it is the minimum-norm
    allocation ``B_w^T (B_w B_w^T)^{-1}``, the voltages of least Euclidean norm
    that produce a requested acceleration.
    """
    _, input_matrix = dynamics_matrices(params, theta)
    transpose = np.swapaxes(input_matrix, -1, -2)
    gram = input_matrix @ transpose
    return np.swapaxes(np.linalg.solve(gram, input_matrix), -1, -2)


class Coefficients(NamedTuple):
    """The closed-form coefficients of eq. (9) for a symmetric three-wheel layout."""

    a_1: float | Array
    """``-3 g^2 K_t K_b / (2 R_w^2 M_t R_a)``, 1/s: x and y velocity damping."""
    a_2: float | Array
    """``-3 g^2 K_t K_b L^2 / (R_w^2 I_z R_a)``, 1/s: yaw-rate damping."""
    b_1: float | Array
    """``g K_t / (2 R_w M_t R_a)``, (m/s^2)/V."""
    b_2: float | Array
    """``g K_t L / (R_w I_z R_a)``, (rad/s^2)/V. The paper uses it without defining it."""


SYMMETRY_TOLERANCE: Final = 1e-9
"""Largest ``|sum_i exp(i d_i)|`` and ``|sum_i exp(2 i d_i)|`` of a symmetric layout.

Both sums vanish exactly for three drive directions 120 deg apart; the tolerance
admits angles rounded to double precision (or to about 1e-9 rad) and nothing else.
"""


def has_symmetric_layout(layout: Robot | Sequence[float] | npt.ArrayLike) -> bool:
    """True for three wheels 120 deg apart, in any order and offset: eq. (9) has closed forms.

    Then ``B_k B_k^T = diag(3/2, 3/2, 3 L^2)``, ``A_w = diag(a_1, a_1, a_2)`` is
    constant and :func:`coefficients` applies. This is the one definition of a
    symmetric layout in the toolbox (:data:`SYMMETRY_TOLERANCE`).

    Parameters
    ----------
    layout : RobotParams, RobotArrays or sequence of float
        A robot (or a batch sharing one layout), or its wheel angles in rad.
    """
    angles = getattr(layout, "wheel_angles", layout)
    angles = np.asarray(angles, dtype=float)
    if angles.shape[-1] != 3:
        return False
    # The sums of exp(i d) and exp(2 i d) vanish exactly for three directions 120 deg
    # apart, in any order and with any offset; then B_k B_k^T = diag(3/2, 3/2, 3 L^2).
    phasors = np.exp(1j * angles)
    first = np.abs(phasors.sum(axis=-1))
    second = np.abs((phasors**2).sum(axis=-1))
    return bool(np.all(first <= SYMMETRY_TOLERANCE) and np.all(second <= SYMMETRY_TOLERANCE))


def has_balanced_layout(layout: Robot | Sequence[float] | npt.ArrayLike) -> bool:
    """True for ``n >= 3`` drive directions whose first and second phasor sums vanish.

    Then ``B_k B_k^T = diag(n/2, n/2, n L^2)`` is diagonal, ``A_w = R A_b R^T`` is
    constant and diagonal with equal x and y entries, and the nominal allocation gives
    ``B_w(theta) B_w^+(theta_k) = diag(r) R(theta - theta_k)`` for any plant whose motors
    and mass differ from the nominal (all wheels alike): what the sampled certificate
    (``design.sampled``) needs. Three wheels 120 deg apart (:func:`has_symmetric_layout`)
    and four at 90 deg are balanced. Same tolerance, :data:`SYMMETRY_TOLERANCE`.
    """
    angles = np.asarray(getattr(layout, "wheel_angles", layout), dtype=float)
    if angles.shape[-1] < 3:
        return False
    phasors = np.exp(1j * angles)
    first = np.abs(phasors.sum(axis=-1))
    second = np.abs((phasors**2).sum(axis=-1))
    return bool(np.all(first <= SYMMETRY_TOLERANCE) and np.all(second <= SYMMETRY_TOLERANCE))


def coefficients(params: Robot) -> Coefficients:
    """``a_1, a_2, b_1, b_2`` of eq. (9), with ``A_w = diag(a_1, a_1, a_2)``.

    With a gear ratio ``g`` the paper's ``K_t^2`` becomes ``g^2 K_t K_b`` and
    ``K_t`` becomes ``g K_t``.

    Raises
    ------
    ParameterError
        If the layout is not three wheels 120 deg apart, where no such closed form holds.
    """
    if not has_symmetric_layout(params):
        angles = np.asarray(params.wheel_angles, dtype=float)
        raise ParameterError(
            f"coefficients need three wheels 120 deg apart, got wheel_angles "
            f"{np.round(angles, 6).tolist()}; use dynamics_matrices for other layouts"
        )
    damping, force = params.damping_gain, params.force_gain
    arm = params.body_radius
    return Coefficients(
        a_1=-1.5 * damping / params.mass,
        a_2=-3.0 * damping * arm**2 / params.inertia,
        b_1=force / (2.0 * params.mass),
        b_2=force * arm / params.inertia,
    )


def as_nlsys(params: RobotParams, *, name: str = "omni_robot") -> control.NonlinearIOSystem:
    """The plant of eq. (9) as a python-control ``NonlinearIOSystem``, for users of that library.

    States ``conventions.STATE``, inputs the wheel voltages ``u_1 .. u_n`` (V),
    outputs the full state. python-control is imported here, not at module load.
    """
    import control

    def update(t: float, x: Array, u: Array, p: object) -> Array:
        return state_derivative(params, x, u)

    def output(t: float, x: Array, u: Array, p: object) -> Array:
        return np.asarray(x, dtype=float)

    return control.nlsys(
        update,
        output,
        states=list(STATE),
        inputs=list(wheel_names(params.n_wheels)),
        outputs=list(STATE),
        name=name,
    )
