"""The matched-perturbation bound ``delta`` of eq. (51), computed from the uncertainty box.

Derivation
----------
The controller uses the nominal model ``(A_hat, B_hat)`` in eq. (35),
``U_C = B_hat^+ (P_des'' - A_hat P_w' - U)`` with ``B_hat B_hat^+ = I``; the real
robot obeys eq. (9) with its own ``(A, B)`` plus a world-frame load ``F``
(eq. (1)): ``P_w'' = A P_w' + B U_C + H F``. Since
``P_des'' = A_hat P_w' + B_hat U_C + U``, the error ``e = P_des - P_w`` obeys

.. math::

    e'' = U + d, \\qquad
    d = (\\hat A - A) P_w' + (\\hat B - B) U_C - H F,

that is eq. (42) with ``d`` the nominal prediction of the acceleration minus
the real one, at the same velocity and voltage. It equals the form
``(I - B B_hat^+)(P_des'' - U) - (A - B B_hat^+ A_hat) P_w' - H F`` (substitute
``P_des'' - U = A_hat P_w' + B_hat U_C``); ``tests/design/test_perturbation.py``
checks it against :func:`omni_toolbox.model.acceleration`. ``d`` depends on
``U`` through ``U_C`` (the uncertainty is multiplicative); writing it with
``U_C`` shows that the reference acceleration drops out once ``U`` is bounded
by what the voltage limit permits, ``|u_k| <= V`` for every wheel (no
saturation), which is what we do.

Structure: ``A = -diag(alpha) G(theta)``, ``G = R B_k B_k^T R^T``;
``B = diag(beta) W(theta)``, ``W = R B_k``; ``H = diag(h)``, with per-axis
scalars ``alpha``, ``beta`` and ``h`` read off the model's matrices
(:func:`omni_toolbox.model.dynamics_matrices`, by :func:`_scalars`; they are
``g^2 K_t K_b / (R_a R_w^2) h``, ``g K_t / (R_w R_a) h`` and
``(1/M_t, 1/M_t, 1/I_z)``). The
body radius and wheel angles are exact (:mod:`design.uncertainty`), so only
the scalars are uncertain and, per axis ``i``,

.. math::

    |d_i| \\le |\\hat\\alpha_i - \\alpha_i| \\max_\\theta \\sum_j |G_{ij}(\\theta)| v_j
    + |\\hat\\beta_i - \\beta_i| \\max_\\theta \\|W_i(\\theta)\\|_1 V + h_i \\bar F_i,

with ``v`` the velocity envelope, ``V`` the voltage limit and ``F_bar`` the
load bound (``force`` on x and y, ``torque`` on theta).

The bound is **analytic** (an upper bound, not a sample):

* ``alpha_i``, ``beta_i``, ``h_i`` are monomials in positive parameters, so
  their exact ranges over the box are their values at the box corners, and
  each absolute difference is maximised over those ranges separately;
* for a fixed plant, the maximum of a linear form over the velocity, voltage
  and load boxes is the sum of the absolute coefficients times the bounds;
* the maximum over the heading is taken on a grid of ``HEADING_SAMPLES``
  points plus a Lipschitz allowance (``n max(1, L)^2 sum(v) dtheta / 2`` and
  ``n V dtheta / 2``), so no heading between grid points can exceed it.

The bound is for the continuous-time relation. On the DSP the voltage is
computed from the state one sample earlier and held (ZOH), which adds
``O(T_s)`` terms (the heading, velocity and reference move during the two
samples); ``rho = (1 + margin) delta`` leaves room for them, and
``tests/design/test_guarantee.py`` checks ``|s| <= Phi`` in a sampled,
delayed closed loop at the corners of the box and inside it.

:func:`perturbation_bound` also returns the largest ``|d_i|`` attained at the
corners of the box (exact per corner, on the heading grid): a lower bound on
the true supremum that shows how conservative the analytic bound is.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from omni_toolbox import model
from omni_toolbox.params import RobotArrays, RobotParams, stack_params
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = ["HEADING_SAMPLES", "PerturbationBound", "perturbation", "perturbation_bound"]

HEADING_SAMPLES = 720
"""Headings on ``[0, 2 pi)`` for the maximum over ``theta``."""

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PerturbationBound:
    """``delta`` per axis with its parts, in m/s^2 (x, y) and rad/s^2 (theta)."""

    delta: tuple[float, float, float]
    """Analytic upper bound of ``|d_i|`` over the box (module docstring)."""
    damping_part: tuple[float, float, float]
    """From ``(A_hat - A) P_w'``."""
    input_part: tuple[float, float, float]
    """From ``(B_hat - B) U_C``."""
    load_part: tuple[float, float, float]
    """From ``H F``."""
    delta_corners: tuple[float, float, float]
    """Largest ``|d_i|`` at the box corners (a lower bound of the supremum)."""
    input_gain_ratio: tuple[float, float]
    """Smallest and largest ``beta_i / beta_hat_i`` over the box and the axes."""
    velocity_envelope: tuple[float, float, float]
    """``v``: bound of ``|P_w'|`` per axis used, m/s, m/s, rad/s."""
    voltage: float
    """``V``: wheel voltage bound used, V."""


def _scalars(robot: RobotParams | RobotArrays) -> tuple[Array, Array, Array]:
    """``alpha``, ``beta`` and ``h`` of the module docstring, each of shape (3,) or (B, 3).

    Read off eq. (9) as :func:`omni_toolbox.model.dynamics_matrices` writes it, at
    ``theta = 0`` where ``R = I``: ``A_w = -diag(alpha) B_k B_k^T`` and
    ``B_w = diag(beta) B_k``, so ``alpha_i = -(A_w)_ii / (B_k B_k^T)_ii`` and
    ``beta_i = (B_w B_k^T)_ii / (B_k B_k^T)_ii`` (the Gram diagonal is positive
    for any layout that spans the plane). ``h`` is the diagonal of ``H``.
    """
    damping, input_matrix = model.dynamics_matrices(robot, 0.0)
    wheels = model.wheel_matrix(robot)
    gram = np.diagonal(wheels @ np.swapaxes(wheels, -1, -2), axis1=-2, axis2=-1)
    alpha = -np.diagonal(damping, axis1=-2, axis2=-1) / gram
    beta = np.diagonal(input_matrix @ np.swapaxes(wheels, -1, -2), axis1=-2, axis2=-1) / gram
    h = np.diagonal(model.inverse_mass_matrix(robot), axis1=-2, axis2=-1)
    return alpha, beta, h


@functools.lru_cache(maxsize=16)
def _corner_scalars(robot: RobotParams, uncertainty: UncertaintySpec) -> Array:
    """``alpha, beta, h`` at every corner of the box, shape (corners, 3, 3); cached."""
    alpha, beta, h = _scalars(stack_params(uncertainty.corners(robot)))
    return np.stack([alpha, beta, h], axis=1)


@functools.lru_cache(maxsize=16)
def _heading_tables(robot: RobotParams) -> tuple[Array, Array]:
    """``|G(theta)|`` on the heading grid, shape (N, 3, 3), and ``max_theta ||W_i||_1``; cached."""
    theta = np.linspace(0.0, 2.0 * np.pi, HEADING_SAMPLES, endpoint=False)
    world = model.rotation(theta) @ model.wheel_matrix(robot)  # W(theta), (N, 3, n)
    gram = world @ np.swapaxes(world, -1, -2)  # G(theta), (N, 3, 3)
    return np.abs(gram), np.max(np.sum(np.abs(world), axis=-1), axis=0)


def _heading_norms(robot: RobotParams, velocity: Array) -> tuple[Array, Array, float, float]:
    """Grid maxima over the heading of ``sum_j |G_ij| v_j`` and ``||W_i||_1``, and allowances.

    The allowances (Lipschitz constant times half the grid step) make
    ``grid maximum + allowance`` an upper bound over every heading.
    """
    abs_gram, w_norm = _heading_tables(robot)
    step = 2.0 * np.pi / HEADING_SAMPLES
    n = robot.n_wheels
    # Every entry of G is a sum of n products of cos, sin and L; of W, of cos and sin.
    lipschitz_g = n * max(1.0, robot.body_radius) ** 2 * float(np.sum(velocity))
    g_norm = np.max(abs_gram @ velocity, axis=0)
    return g_norm, w_norm, lipschitz_g * step / 2.0, n * step / 2.0


def perturbation_bound(
    robot: RobotParams,
    uncertainty: UncertaintySpec,
    *,
    velocity_envelope: tuple[float, float, float],
    voltage: float | None = None,
) -> PerturbationBound:
    """``delta`` per axis: the bound of ``|d|`` in ``e'' = U + d`` (eqs. (42), (51)).

    Parameters
    ----------
    robot : RobotParams
        The nominal robot, the controller's model.
    uncertainty : UncertaintySpec
        The box of real robots and loads.
    velocity_envelope : tuple of 3 float
        Bound of ``|P_w'|`` per axis, m/s, m/s, rad/s.
    voltage : float, optional
        Bound of every wheel voltage, V; default ``robot.voltage_limit``.

    Returns
    -------
    PerturbationBound
        See the module docstring for how each part is computed.
    """
    v = np.asarray(velocity_envelope, dtype=float)
    volts = robot.voltage_limit if voltage is None else float(voltage)
    alpha_hat, beta_hat, _ = _scalars(robot)
    scalars = _corner_scalars(robot, uncertainty)  # (C, 3, 3)
    alpha, beta, h = scalars[:, 0], scalars[:, 1], scalars[:, 2]
    g_norm, w_norm, g_allowance, w_allowance = _heading_norms(robot, v)
    loads = np.array([uncertainty.force, uncertainty.force, uncertainty.torque])
    damping_part = np.max(np.abs(alpha_hat - alpha), axis=0) * (g_norm + g_allowance)
    input_part = np.max(np.abs(beta_hat - beta), axis=0) * (w_norm + w_allowance) * volts
    load_part = np.max(h, axis=0) * loads
    per_corner = (
        np.abs(alpha_hat - alpha) * g_norm + np.abs(beta_hat - beta) * w_norm * volts + h * loads
    )
    ratio = beta / beta_hat
    return PerturbationBound(
        delta=_triple(damping_part + input_part + load_part),
        damping_part=_triple(damping_part),
        input_part=_triple(input_part),
        load_part=_triple(load_part),
        delta_corners=_triple(np.max(per_corner, axis=0)),
        input_gain_ratio=(float(np.min(ratio)), float(np.max(ratio))),
        velocity_envelope=_triple(v),
        voltage=volts,
    )


def perturbation(
    nominal: RobotParams,
    real: RobotParams,
    pose: npt.ArrayLike,
    velocity: npt.ArrayLike,
    voltage: npt.ArrayLike,
    load: npt.ArrayLike | None = None,
) -> Array:
    """``d = (A_hat - A) P_w' + (B_hat - B) U_C - H F`` (module docstring), shape (..., 3).

    The nominal acceleration predicted by the controller's model minus the real one.
    """
    predicted = model.acceleration(nominal, pose, velocity, voltage)
    actual = model.acceleration(real, pose, velocity, voltage, load)
    return predicted - actual


def _triple(values: Array) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))
