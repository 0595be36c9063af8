"""The starting point of the fit: equation-error linear least squares on smoothed velocities.

Wheel speeds and accelerations come from a Savitzky-Golay filter (cubic, over
:data:`SMOOTHING` s) of the logged wheel angles, which also averages the
encoder quantisation. The body velocity ``v_b`` and acceleration follow from the
rim speeds ``v = B_k^T v_b`` (eq. (5)) by least squares. In the body frame
eqs. (4) and (8) read, for a wheel traction ``f_i = g (u_i - kb v_i - e_i
tanh(v_i / speed))``,

.. math::

    \\dot v_{bx} - \\omega v_{by} = \\frac{g}{M_t} \\sum_i \\cos d_i (\\ldots), \\quad
    \\dot v_{by} + \\omega v_{bx} = \\frac{g}{M_t} \\sum_i \\sin d_i (\\ldots), \\quad
    \\dot\\omega = \\frac{g L}{I_z} \\sum_i (\\ldots),

linear in ``g/M_t``, ``(g/M_t) kb``, ``(g/M_t) e_i`` (translation) and in the
same three with ``g L/I_z`` (rotation). Samples at the voltage limit are left
out (the voltage applied there is not known to be the one logged). The
estimate is biased by the smoothing (it is only the start of the output-error
fit); it also gives each log's initial body velocity.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.signal import savgol_filter

from omni_toolbox.identify.logs import Log
from omni_toolbox.params import RobotParams

__all__ = ["SMOOTHING", "InitialEstimate", "body_motion", "equation_error"]

Array = npt.NDArray[np.float64]

SMOOTHING = 0.04
"""Length of the Savitzky-Golay window, s."""


@dataclass(frozen=True)
class InitialEstimate:
    """Groups and initial velocities from the equation error.

    ``force_over_mass`` ``g/M_t`` ((m/s^2)/V), ``force_over_inertia`` ``g L/I_z``
    ((rad/s^2)/V), ``back_emf`` ``K_b N/R_w`` (V s/m), ``coulomb`` ``e_i`` (V per
    wheel), ``initial_velocity`` one body velocity ``[v_x, v_y, omega]`` per log.
    ``valid`` is False when a group came out non-positive (then the caller
    starts from the nominal robot instead).
    """

    force_over_mass: float
    force_over_inertia: float
    back_emf: float
    coulomb: Array
    initial_velocity: tuple[Array, ...]
    valid: bool


def _window(log: Log) -> int:
    samples = max(7, round(SMOOTHING / log.sample_time))
    samples = min(samples, log.n_samples)
    return samples if samples % 2 else samples - 1  # an odd window, centred on each sample


def body_motion(log: Log, robot: RobotParams) -> tuple[Array, Array, Array]:
    """Smoothed ``(rim speed (N, n), body velocity (N, 3), body acceleration (N, 3))``."""
    assert log.wheel_angle is not None
    window = _window(log)
    h = log.sample_time
    omega = savgol_filter(log.wheel_angle, window, 3, deriv=1, delta=h, axis=0)
    omega_dot = savgol_filter(log.wheel_angle, window, 3, deriv=2, delta=h, axis=0)
    angles = np.asarray(robot.wheel_angles)
    b_k_t = np.column_stack(
        [np.cos(angles), np.sin(angles), np.full(len(angles), robot.body_radius)]
    )
    inverse = np.linalg.pinv(b_k_t)  # rim speeds -> body velocity, eq. (5)
    rim = robot.wheel_radius * omega
    return rim, rim @ inverse.T, (robot.wheel_radius * omega_dot) @ inverse.T


def equation_error(logs: Sequence[Log], robot: RobotParams, *, speed: float) -> InitialEstimate:
    """Linear least squares of the body-frame equations (module docstring) over all logs."""
    angles = np.asarray(robot.wheel_angles)
    cos, sin = np.cos(angles), np.sin(angles)
    rows_t: list[Array] = []
    rhs_t: list[Array] = []
    rows_r: list[Array] = []
    rhs_r: list[Array] = []
    initial = []
    for log in logs:
        rim, velocity, accel = body_motion(log, robot)
        initial.append(velocity[0].copy())
        keep = np.all(np.abs(log.voltage) < 0.999 * robot.voltage_limit, axis=1)
        u, v, smooth = log.voltage[keep], rim[keep], np.tanh(rim[keep] / speed)
        vel, acc = velocity[keep], accel[keep]
        for direction, target in (
            (cos, acc[:, 0] - vel[:, 2] * vel[:, 1]),
            (sin, acc[:, 1] + vel[:, 2] * vel[:, 0]),
        ):
            rows_t.append(np.column_stack([u @ direction, -(v @ direction), -smooth * direction]))
            rhs_t.append(target)
        rows_r.append(np.column_stack([u.sum(axis=1), -v.sum(axis=1), -smooth]))
        rhs_r.append(acc[:, 2])
    theta_t = np.linalg.lstsq(np.vstack(rows_t), np.concatenate(rhs_t), rcond=None)[0]
    theta_r = np.linalg.lstsq(np.vstack(rows_r), np.concatenate(rhs_r), rcond=None)[0]
    p1, p2 = float(theta_t[0]), float(theta_r[0])
    valid = p1 > 0.0 and p2 > 0.0 and theta_t[1] > 0.0 and theta_r[1] > 0.0
    if not valid:
        return InitialEstimate(
            math.nan, math.nan, math.nan, np.zeros(len(angles)), tuple(initial), False
        )
    # The translation sees the back-EMF through two axes and usually more motion.
    back_emf = math.sqrt((theta_t[1] / p1) * (theta_r[1] / p2))
    coulomb = 0.5 * (theta_t[2:] / p1 + theta_r[2:] / p2)
    return InitialEstimate(p1, p2, back_emf, coulomb, tuple(initial), True)
