"""The symbolic model against the numeric one, :mod:`omni_toolbox.model`.

:func:`lambdify_model` turns ``A_w``, ``B_w``, ``T`` and the Jacobian of eq.
(9) into NumPy functions once; the ``compare_*`` functions evaluate both
models on given robots and headings and return the largest relative error.
Models derived for symbolic wheel angles take the angles as arguments, so one
lambdified model covers every layout with that many wheels.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import sympy as sp

from derivation.model import SymbolicModel
from derivation.symbols import PARAMETER_FIELDS
from omni_toolbox import model as numeric
from omni_toolbox.exceptions import NotApplicableError, ShapeError
from omni_toolbox.params import RobotParams

__all__ = [
    "LambdifiedModel",
    "compare_coefficients",
    "compare_jacobian",
    "compare_matrices",
    "lambdify_model",
    "relative_error",
]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class LambdifiedModel:
    """NumPy functions of the symbolic model, all with arguments ``(parameters, theta, angles)``.

    ``parameters`` is the tuple of :data:`derivation.symbols.PARAMETER_FIELDS`
    values; ``angles`` the numeric values of the model's free wheel-angle
    symbols (empty for a layout with exact numeric angles). ``jacobian`` also
    takes ``velocity`` and ``voltages``.
    """

    source: SymbolicModel
    angle_symbols: tuple[sp.Symbol, ...]
    H: Callable[..., Array]
    B_k: Callable[..., Array]
    R: Callable[..., Array]
    T: Callable[..., Array]
    A_w: Callable[..., Array]
    B_w: Callable[..., Array]
    force_gain: Callable[..., Array]
    damping_gain: Callable[..., Array]
    jacobian: Callable[..., Array]
    coefficients: Callable[..., Array] | None

    def arguments(self, params: RobotParams) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(parameters, angles)`` for ``params``; checks that its layout is the model's."""
        values = tuple(float(getattr(params, field)) for field, _, _ in PARAMETER_FIELDS)
        if params.n_wheels != self.source.n_wheels:
            raise ShapeError(
                f"robot has {params.n_wheels} wheels but the symbolic model has "
                f"{self.source.n_wheels}"
            )
        if self.angle_symbols:
            return values, tuple(params.wheel_angles)
        exact = np.array([float(a) for a in self.source.wheel_angles])
        difference = np.angle(np.exp(1j * (np.asarray(params.wheel_angles) - exact)))
        if np.max(np.abs(difference)) > 1e-12:
            raise NotApplicableError(
                f"robot wheel_angles {params.wheel_angles!r} differ from the symbolic "
                f"model's {tuple(exact.tolist())!r}"
            )
        return values, ()


def lambdify_model(model: SymbolicModel) -> LambdifiedModel:
    """Lambdify every matrix of ``model`` once (NumPy backend)."""
    s = model.symbols
    angle_symbols = tuple(
        sorted(set().union(*(a.free_symbols for a in model.wheel_angles)), key=str)
    )
    parameters = list(s.parameters)
    base = [parameters, s.theta, list(angle_symbols)]

    def function(expr: sp.Basic, extra: Sequence[object] = ()) -> Callable[..., Array]:
        compiled: Callable[..., Array] = sp.lambdify(
            [*base, *extra], expr, modules="numpy", cse=True
        )
        return compiled

    velocity, voltages = list(s.velocity), list(s.voltages)
    acceleration = model.A_w * sp.Matrix(velocity) + model.B_w * sp.Matrix(voltages)
    jacobian = acceleration.jacobian([*s.pose, *velocity, *voltages])
    closed = model.closed
    coefficients = None
    if closed is not None:
        values = [closed.values[c] for c in (closed.a_1, closed.a_2, closed.b_1, closed.b_2)]
        coefficients = function(sp.Tuple(*values))
    return LambdifiedModel(
        source=model,
        angle_symbols=angle_symbols,
        H=function(model.H),
        B_k=function(model.B_k),
        R=function(model.R),
        T=function(model.T),
        A_w=function(model.A_w),
        B_w=function(model.B_w),
        force_gain=function(model.force_gain),
        damping_gain=function(model.damping_gain),
        jacobian=function(jacobian, [velocity, voltages]),
        coefficients=coefficients,
    )


def relative_error(got: npt.ArrayLike, expected: npt.ArrayLike) -> float:
    """``max |got - expected| / max |expected|`` (absolute when ``expected`` is all zero)."""
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    if got.shape != expected.shape:
        raise ShapeError(f"shapes differ: {got.shape} against {expected.shape}")
    scale = float(np.max(np.abs(expected))) if expected.size else 0.0
    error = float(np.max(np.abs(got - expected))) if expected.size else 0.0
    return error / scale if scale > 0.0 else error


def compare_matrices(
    lambdified: LambdifiedModel, params: RobotParams, theta: float
) -> dict[str, float]:
    """Relative errors of ``H, B_k, R, T, A_w, B_w``, the motor gains and the wheel speeds.

    Keys name the matrix and its equation, e.g. ``"(5) T"``.
    """
    values, angles = lambdified.arguments(params)
    args = (values, theta, angles)
    A_num, B_num = numeric.dynamics_matrices(params, theta)
    velocity = np.array([0.3, -0.2, 1.1])
    world = lambdified.R(*args) @ lambdified.B_k(*args)
    return {
        "(1) H": relative_error(lambdified.H(*args), numeric.inverse_mass_matrix(params)),
        "(3) B_k": relative_error(lambdified.B_k(*args), numeric.wheel_matrix(params)),
        "(4) R": relative_error(lambdified.R(*args), numeric.rotation(theta)),
        "(5) T": relative_error(lambdified.T(*args), numeric.kinematics_matrix(params, theta)),
        "(5) omega": relative_error(
            world.T @ velocity / params.wheel_radius, numeric.wheel_speeds(params, theta, velocity)
        ),
        "(8) force gain": relative_error(lambdified.force_gain(*args), params.force_gain),
        "(8) damping gain": relative_error(lambdified.damping_gain(*args), params.damping_gain),
        "(9) A_w": relative_error(lambdified.A_w(*args), A_num),
        "(9) B_w": relative_error(lambdified.B_w(*args), B_num),
    }


def compare_coefficients(lambdified: LambdifiedModel, params: RobotParams) -> float:
    """Relative error of ``model.coefficients`` against the closed forms ``a_1, a_2, b_1, b_2``."""
    if lambdified.coefficients is None:
        raise NotApplicableError(
            "compare_coefficients needs a symbolic model with closed forms "
            "(three wheels 120 deg apart)"
        )
    values, angles = lambdified.arguments(params)
    symbolic = np.array(lambdified.coefficients(values, 0.0, angles), dtype=float)
    return relative_error(symbolic, np.array(numeric.coefficients(params), dtype=float))


def _finite_difference(
    function: Callable[[Array], Array], point: Array, *, step: float = 1e-6
) -> Array:
    """Central differences of ``function`` at ``point``: one column per coordinate."""
    columns = []
    for index in range(point.size):
        h = step * max(1.0, abs(float(point[index])))
        forward, backward = point.copy(), point.copy()
        forward[index] += h
        backward[index] -= h
        columns.append((function(forward) - function(backward)) / (2.0 * h))
    return np.stack(columns, axis=-1)


def compare_jacobian(
    lambdified: LambdifiedModel,
    params: RobotParams,
    pose: npt.ArrayLike,
    velocity: npt.ArrayLike,
    voltages: npt.ArrayLike,
) -> dict[str, float]:
    """The symbolic Jacobian of eq. (9) against central differences of the numeric model.

    Returns the relative errors for ``d P_w'' / d[P_w, P_w', U_C]`` (from
    :func:`omni_toolbox.model.acceleration`) and for the Jacobian of the state
    derivative ``[P_w', P_w'']`` in ``[state, U_C]`` (from
    :func:`omni_toolbox.model.state_derivative`). Central differences are
    accurate to about ``1e-9`` relative here.
    """
    pose = np.asarray(pose, dtype=float)
    velocity = np.asarray(velocity, dtype=float)
    voltages = np.asarray(voltages, dtype=float)
    values, angles = lambdified.arguments(params)
    symbolic = np.asarray(
        lambdified.jacobian(values, float(pose[2]), angles, velocity, voltages), dtype=float
    )
    point = np.concatenate([pose, velocity, voltages])
    n = voltages.size

    def accel(z: Array) -> Array:
        return numeric.acceleration(params, z[:3], z[3:6], z[6:])

    def state(z: Array) -> Array:
        return numeric.state_derivative(params, z[:6], z[6:])

    state_symbolic = np.vstack(
        [np.hstack([np.zeros((3, 3)), np.eye(3), np.zeros((3, n))]), symbolic]
    )
    return {
        "(9) dP''/d[P, P', U_C]": relative_error(symbolic, _finite_difference(accel, point)),
        "(9) d[P', P'']/d[P, P', U_C]": relative_error(
            state_symbolic, _finite_difference(state, point)
        ),
    }
