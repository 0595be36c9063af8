"""What the controller measures: ideal sensing, or wheel encoders with odometry.

* :class:`IdealSensing`: the true pose and velocity.
* :class:`EncoderSensing`: each wheel angle is quantised to encoder counts,
  ``4 * encoder_ppr`` per wheel turn (x4 quadrature decoding, as on the paper's
  FPGA). The pose comes from wheel odometry: the count increments ``dphi`` give
  the body displacement ``db = R_w D^{-1} G_c^{-1} B_c dphi`` (the least-squares
  inverse of the rim-speed map of eq. (5) with ``B_k = D B_c``,
  ``D = diag(1, 1, L)``), rotated to the world frame at the midpoint heading.
  The velocity is either

  - ``"filter"``: the pose difference over ``T_s`` through a first-order
    low-pass ``v_{k+1} = v_k + alpha (dpose / T_s - v_k)``, ``alpha = 1 - exp(-2 pi f_c T_s)``;
  - ``"observer"``: a model-based observer: the nominal model of eq. (9) driven
    by the applied voltages predicts ``[p, v]``, corrected by the odometry pose
    with gains ``l_1 = 1 - a^2``, ``l_2 = (1 - a)^2``, ``a = exp(-2 pi f_c T_s)``,
    which put both error poles at ``z = a`` (exactly so for a double integrator).

The odometry uses the **nominal** wheel radius and body radius; the counts
come from the plant's true wheel angles. The odometry starts at the known
initial pose with the counters at zero and the velocity estimate at rest.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final, Literal

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import ParameterError
from omni_toolbox.params import RobotParams
from omni_toolbox.signals import SENSING_PARAMETER_LAYOUT, sensor_state_layout

if TYPE_CHECKING:
    import casadi

__all__ = [
    "SENSING_PARAMETERS",
    "EncoderSensing",
    "IdealSensing",
    "Sensing",
    "initial_sensor_state",
    "measure_expression",
    "sensing_parameters",
    "sensor_state_size",
]

Array = npt.NDArray[np.float64]

SENSING_PARAMETERS: Final = SENSING_PARAMETER_LAYOUT.elements
"""Order of the sensing parameter vector (nominal odometry constants, filter gains)."""


@dataclass(frozen=True, slots=True)
class IdealSensing:
    """The controller sees the true pose and velocity."""

    kind: Literal["ideal"] = "ideal"


@dataclass(frozen=True, slots=True)
class EncoderSensing:
    """Quantised encoders, wheel odometry and a velocity estimate (module docstring).

    Parameters
    ----------
    cutoff_hz : float
        Low-pass cutoff (``"filter"``) or observer bandwidth (``"observer"``), Hz; > 0.
    velocity : {"filter", "observer"}
    """

    cutoff_hz: float = 20.0
    velocity: Literal["filter", "observer"] = "filter"
    kind: Literal["encoder"] = "encoder"

    def __post_init__(self) -> None:
        cutoff = self.cutoff_hz
        if isinstance(cutoff, bool) or not isinstance(
            cutoff, int | float | np.integer | np.floating
        ):
            raise ParameterError(f"cutoff_hz must be a number in Hz, got {cutoff!r}")
        try:
            number = float(cutoff)
        except OverflowError:  # an integer beyond the float range
            number = math.inf
        if not math.isfinite(number) or number <= 0:
            raise ParameterError(f"cutoff_hz must be a finite number > 0 Hz, got {number:g}")
        object.__setattr__(self, "cutoff_hz", number)
        if self.velocity not in ("filter", "observer"):
            raise ParameterError(f"velocity must be 'filter' or 'observer', got {self.velocity!r}")


Sensing = IdealSensing | EncoderSensing


def sensor_state_size(sensing: Sensing, n_wheels: int) -> int:
    """Size of the sensor state: 0 (ideal) or ``n + 3 + 3 + 3 + n`` (encoder).

    Encoder state: last measured wheel angles (n), odometry pose (3), velocity
    estimate (3), observer pose (3), last applied voltages (n)
    (:func:`omni_toolbox.signals.sensor_state_layout`).
    """
    return sensor_state_layout(sensing.kind, n_wheels).size


def initial_sensor_state(sensing: Sensing, pose: npt.ArrayLike, n_wheels: int) -> Array:
    """The sensor state at ``t = 0`` for robots at rest at ``pose`` (shape ``(B, 3)``)."""
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    layout = sensor_state_layout(sensing.kind, n_wheels)
    if not layout.size:
        return np.zeros((pose.shape[0], 0))
    return layout.pack(
        {"counts": 0.0, "odometry": pose, "estimate": 0.0, "observer": pose, "last_voltage": 0.0}
    )


def sensing_parameters(sensing: Sensing, robot: RobotParams, sample_time: float) -> Array:
    """The vector in the order :data:`SENSING_PARAMETERS` for the **nominal** ``robot``."""
    cutoff = sensing.cutoff_hz if isinstance(sensing, EncoderSensing) else 1.0
    a = math.exp(-2.0 * math.pi * cutoff * sample_time)
    return SENSING_PARAMETER_LAYOUT.pack(
        {
            "wheel_radius": robot.wheel_radius,
            "body_radius": robot.body_radius,
            "counts_per_turn": float(robot.counts_per_wheel_turn),
            "sample_time": sample_time,
            "alpha": 1.0 - a,
            "l_1": 1.0 - a * a,
            "l_2": (1.0 - a) ** 2,
        }
    )


def _odometry_matrix(wheel_angles: Sequence[float]) -> Array:
    """``G_c^{-1} B_c`` (3 x n): body displacement per unit rim travel, before ``D^{-1}``."""
    angles = np.asarray(wheel_angles, dtype=float)
    b_c = np.vstack([np.cos(angles), np.sin(angles), np.ones_like(angles)])
    result: Array = np.linalg.solve(b_c @ b_c.T, b_c)
    return result


def measure_expression(
    sensing: Sensing,
    wheel_angles: Sequence[float],
    sensor_state: casadi.SX,
    pose: casadi.SX,
    velocity: casadi.SX,
    wheel_angle: casadi.SX,
    p_sense: casadi.SX,
    nominal_acceleration: object,
) -> tuple[casadi.SX, casadi.SX, casadi.SX]:
    """One sample of the sensor: ``(measured pose, measured velocity, next sensor state)``.

    ``pose``, ``velocity`` and ``wheel_angle`` are the plant's true values at the
    sample; ``nominal_acceleration(theta, velocity, voltage)`` is the nominal model
    for the observer. The last ``n`` entries of the returned state still hold
    the previous voltages; the closed loop overwrites them with the new ones.
    """
    import casadi as ca

    if isinstance(sensing, IdealSensing):
        return pose, velocity, sensor_state
    q = SENSING_PARAMETER_LAYOUT.split(p_sense)
    radius, arm = q["wheel_radius"], q["body_radius"]
    counts, t_s = q["counts_per_turn"], q["sample_time"]
    alpha, l_1, l_2 = q["alpha"], q["l_1"], q["l_2"]
    x = sensor_state_layout(sensing.kind, len(wheel_angles)).split(sensor_state)
    previous, odometry, estimate = x["counts"], x["odometry"], x["estimate"]
    observer, last_voltage = x["observer"], x["last_voltage"]
    quantum = 2.0 * math.pi / counts
    measured = ca.floor(wheel_angle / quantum) * quantum  # encoder counts, x4 decoding
    travel = radius * (measured - previous)
    body = ca.mtimes(ca.DM(_odometry_matrix(wheel_angles)), travel)
    body = ca.vertcat(body[0], body[1], body[2] / arm)
    heading = odometry[2] + 0.5 * body[2]  # midpoint rule
    c, s = ca.cos(heading), ca.sin(heading)
    step = ca.vertcat(c * body[0] - s * body[1], s * body[0] + c * body[1], body[2])
    new_pose = odometry + step
    if sensing.velocity == "filter":
        new_estimate = estimate + alpha * (step / t_s - estimate)
        new_observer = observer
        velocity_out = new_estimate
    else:
        predicted_pose = observer + t_s * estimate
        accel = nominal_acceleration(observer[2], estimate, last_voltage)  # type: ignore[operator]
        predicted_velocity = estimate + t_s * accel
        residual = new_pose - predicted_pose
        new_observer = predicted_pose + l_1 * residual
        new_estimate = predicted_velocity + (l_2 / t_s) * residual
        velocity_out = new_estimate
    state = ca.vertcat(measured, new_pose, new_estimate, new_observer, last_voltage)
    return new_pose, velocity_out, state
