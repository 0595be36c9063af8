"""Actuator authority and the voltage the law needs: when ``|s| <= Phi`` is a certificate.

The switching bounds (:mod:`design.bounds`) give ``|s| <= Phi``, hence the error
envelope of :mod:`design.transient`, for every plant of the box and every load
within its bounds, *provided the drives deliver what the law asks*. A saturated
wheel is a perturbation no ``delta`` of eq. (51) covers (and the anti-windup
then changes what ``s`` measures). So a design is **certified** only if the
worst-case voltage of every wheel stays within ``voltage_limit``.

Voltage needed
--------------
Eq. (35) with the law of eq. (52), ``U = -K_p e - K_d e' - rho sat(s/Phi)``,
and ``P_w' = P_des' - e'``, written with the nominal model as
:func:`omni_toolbox.model.input_allocation` and
:func:`~omni_toolbox.model.dynamics_matrices` give it,
``B_w^+(theta) = M R(theta)^T`` and ``A_w(theta) = R A_b R^T``:

.. math::

    U_C = M R^T (P_{des}'' - A_w P_{des}') + M (K_d + A_b) R^T e'
          + M R^T (K_p e + \\rho\\, \\sigma), \\qquad |\\sigma_i| \\le 1.

(``R^T K_d = K_d R^T`` needs ``K_dx = K_dy``; otherwise ``K_d e'`` is bounded
with the ``K_p e`` term and ``A_b`` alone multiplies ``e'``.) Per wheel ``k`` and
sample ``t`` of each design scenario:

* the **feedforward** ``M_k R^T (P_des'' - A_w P_des')`` is exactly
  ``a cos(theta) + b sin(theta) + c``; its largest magnitude over the heading
  band ``theta_des(t) +- e_bar_theta(t)`` is computed in closed form;
* the **error terms**: ``R^T`` turns the x-y part and keeps its length, so
  ``|m . R^T q| <= ||m_xy|| hypot(q_x, q_y) + |m_theta| |q_theta|`` with ``q``
  bounded by the error envelope (``e_bar``, ``e_bar'``) and ``rho``.

The need is the largest sum over the samples and scenarios. It is an estimate,
shown only where the sampled proof (:mod:`design.sampled`) does not apply: that
proof computes the need it certifies itself, sample by sample.

Authority
---------
The acceleration the drives give along one axis alone (the others zero), at
rest (no back-EMF), with every ``|u_k| <= voltage_limit``, at the least
favourable heading, through the controller's allocation:
``V / max_k ||M_k,xy||`` for x and y and ``V / max_k |M_k,theta|`` for theta
(``3 b_1 V`` and ``3 b_2 V`` for three wheels 120 deg apart). The
**demand** per axis (the largest acceleration the law may ask on that axis:
feedforward, PD correction over the error envelope and ``rho``) is reported
beside it, to name the axis at fault when a wheel saturates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from design.transient import STEADY_WINDOW, ScenarioSamples
from omni_toolbox import model
from omni_toolbox.conventions import AXES
from omni_toolbox.params import RobotParams

__all__ = [
    "Certificate",
    "VoltageNeed",
    "axis_authority",
    "voltage_need",
]

Array = npt.NDArray[np.float64]

_UNITS = ("m/s^2", "m/s^2", "rad/s^2")


class Proof(Protocol):
    """What the certificate line quotes of the proof (``design.sampled.SampledBound``)."""

    @property
    def steady_error(self) -> tuple[float, float, float]:
        """Proven ``|e|`` over the last second, m, m, rad."""
        ...  # pragma: no cover - protocol

    @property
    def timing(self) -> str:
        """The timing the proof covers."""
        ...  # pragma: no cover - protocol


@dataclass(frozen=True, slots=True)
class VoltageNeed:
    """The worst-case wheel voltages of a design (module docstring)."""

    voltage_needed: tuple[float, ...]
    """Per wheel, V: the largest ``|u_k|`` the law may ask."""
    feedforward: tuple[float, ...]
    """Per wheel, V: the feedforward part alone (the reference, no error, no ``rho``)."""
    demand: tuple[float, float, float]
    """Per axis: the largest acceleration the law may ask, m/s^2, m/s^2, rad/s^2."""
    worst_scenario: str
    """The design scenario where the largest need occurs."""
    worst_time: float
    """When it occurs, s."""


@dataclass(frozen=True, slots=True)
class Certificate:
    """Whether ``|s| <= Phi`` and the error bound hold, and why (module docstring).

    Attributes
    ----------
    certified : bool
        True when every wheel's worst-case voltage is within ``voltage_limit``.
    reason : str
        One line: what is certified, or why not (``"not certified: the drives
        saturate (...)"``).
    voltage_needed : tuple of float
        Worst-case ``|u_k|`` per wheel, V.
    voltage_limit : float
        The drives' limit, V (``RobotParams.voltage_limit``).
    authority : tuple of 3 float
        Acceleration the drives give per axis at rest at full voltage, m/s^2, m/s^2, rad/s^2.
    demand : tuple of 3 float
        Largest acceleration the law may ask per axis, same units.
    saturating_wheels : tuple of int
        Wheels (1-based) whose need exceeds the limit.
    limiting_axes : tuple of str
        Axes whose demand exceeds their authority.
    scenarios : tuple of str
        The design scenarios the certificate is for (their references and initial poses).
    refused : bool
        Not certified because the bound's assumptions fail, whatever the voltages.
    """

    certified: bool
    reason: str
    voltage_needed: tuple[float, ...]
    voltage_limit: float
    authority: tuple[float, float, float]
    demand: tuple[float, float, float]
    saturating_wheels: tuple[int, ...]
    limiting_axes: tuple[str, ...]
    scenarios: tuple[str, ...]
    refused: bool = False
    """True when the bound's own assumptions fail on the design scenarios (not the drives)."""


def _allocation(robot: RobotParams) -> tuple[Array, Array]:
    """``M = B_w^+(0)`` (n, 3) and ``A_b = A_w(0)`` (3, 3) of the nominal robot."""
    damping, _ = model.dynamics_matrices(robot, 0.0)
    return model.input_allocation(robot, 0.0), damping


def axis_authority(robot: RobotParams, voltage: float | None = None) -> tuple[float, float, float]:
    """Acceleration per axis at rest at full voltage, least favourable heading (module doc)."""
    volts = robot.voltage_limit if voltage is None else float(voltage)
    allocation, _ = _allocation(robot)
    planar = float(np.max(np.hypot(allocation[:, 0], allocation[:, 1])))
    yaw = float(np.max(np.abs(allocation[:, 2])))
    return (volts / planar, volts / planar, volts / yaw)


def _band_peak(
    cos_part: Array, sin_part: Array, constant: Array, centre: Array, half_width: Array
) -> Array:
    """``max |a cos(t) + b sin(t) + c|`` over ``t`` in ``centre +- half_width`` (broadcast)."""
    amplitude = np.hypot(cos_part, sin_part)
    phase = np.arctan2(sin_part, cos_part)
    low, high = centre - half_width, centre + half_width
    # a cos t + b sin t = amplitude cos(t - phase): its extremes on the band are at the
    # ends, or 1 (-1) where the band holds phase (phase + pi) modulo 2 pi.
    ends = np.stack([np.cos(low - phase), np.cos(high - phase)])
    holds_max = np.ceil((low - phase) / (2 * np.pi)) <= np.floor((high - phase) / (2 * np.pi))
    holds_min = np.ceil((low - phase - np.pi) / (2 * np.pi)) <= np.floor(
        (high - phase - np.pi) / (2 * np.pi)
    )
    top = np.where(holds_max, 1.0, np.max(ends, axis=0))
    bottom = np.where(holds_min, -1.0, np.min(ends, axis=0))
    return np.maximum(np.abs(amplitude * top + constant), np.abs(amplitude * bottom + constant))


def _feedforward(robot: RobotParams, samples: ScenarioSamples, heading_error: Array) -> Array:
    """Per sample and wheel, the largest ``|M_k R^T (P_des'' - A_w P_des')|`` on the band."""
    ref = samples.reference

    def command(theta: float) -> Array:
        damping, _ = model.dynamics_matrices(robot, theta)
        wanted = ref.acceleration - ref.velocity @ damping.T
        return wanted @ model.input_allocation(robot, theta).T  # (N, n)

    at_0, at_half, at_pi = command(0.0), command(0.5 * math.pi), command(math.pi)
    constant = 0.5 * (at_0 + at_pi)
    cos_part = 0.5 * (at_0 - at_pi)
    sin_part = at_half - constant
    centre = ref.pose[:, 2:3]
    return _band_peak(cos_part, sin_part, constant, centre, heading_error[:, None])


def _planar(row: Array, bound: Array) -> Array:
    """``||row_xy|| hypot(q_x, q_y) + |row_theta| q_theta`` for rows (n, 3), bounds (..., 3)."""
    return np.hypot(bound[..., 0], bound[..., 1])[..., None] * np.hypot(row[:, 0], row[:, 1]) + (
        bound[..., 2:3] * np.abs(row[:, 2])
    )


def voltage_need(
    robot: RobotParams,
    cases: Sequence[tuple[ScenarioSamples, Array, Array]],
    *,
    kp: Array,
    kd: Array,
    rho: Array,
) -> VoltageNeed:
    """Worst-case voltage per wheel over the design scenarios (module docstring).

    Parameters
    ----------
    robot : RobotParams
        The nominal robot (the controller's model).
    cases : sequence of (ScenarioSamples, e_bar, de_bar)
        Each design scenario with its error envelope (:func:`design.transient.error_envelope`),
        ``(N, 3)`` each.
    kp, kd, rho : ndarray, shape (3,)
        PD gains of eq. (47) and switching gains of eq. (52), per axis.
    """
    allocation, damping = _allocation(robot)
    equal_rate_gains = math.isclose(float(kd[0]), float(kd[1]), rel_tol=1e-12)
    rate_matrix = (np.diag(kd) if equal_rate_gains else 0.0) + damping
    rate_rows = allocation @ rate_matrix
    best = np.zeros(allocation.shape[0])
    feedforward = np.zeros_like(best)
    demand = np.zeros(3)
    worst = ("", 0.0, -1.0)
    for samples, e_bar, de_bar in cases:
        ff = _feedforward(robot, samples, e_bar[:, 2])
        error_terms = kp * e_bar + rho + (0.0 if equal_rate_gains else kd * de_bar)
        need = ff + _planar(rate_rows, de_bar) + _planar(allocation, error_terms)
        peak = np.max(need, axis=0)
        best = np.maximum(best, peak)
        feedforward = np.maximum(feedforward, np.max(ff, axis=0))
        flat = int(np.argmax(np.max(need, axis=1)))
        if float(np.max(need)) > worst[2]:
            worst = (samples.scenario.name, float(samples.times[flat]), float(np.max(need)))
        ref = samples.reference
        velocity = np.abs(ref.velocity) + de_bar
        axis_demand = (
            np.abs(ref.acceleration) + velocity @ np.abs(damping).T + kp * e_bar + kd * de_bar + rho
        )
        demand = np.maximum(demand, np.max(axis_demand, axis=0))
    return VoltageNeed(
        voltage_needed=tuple(float(v) for v in best),
        feedforward=tuple(float(v) for v in feedforward),
        demand=(float(demand[0]), float(demand[1]), float(demand[2])),
        worst_scenario=worst[0],
        worst_time=worst[1],
    )


def certify(
    robot: RobotParams,
    need: VoltageNeed,
    *,
    scenarios: Sequence[str],
    bound: str,
    joins: Sequence[float] = (),
    voltage: float | None = None,
    refusal: str | None = None,
    sampled: Proof | None = None,
) -> Certificate:
    """The :class:`Certificate` of a design whose worst-case voltages are ``need``.

    ``voltage`` is the range ``|u_k| <= V`` the design's ``delta`` was sized for
    (the voltage bound): the need is checked against ``min(V, voltage_limit)``, since a
    wheel above ``V`` leaves the range ``delta`` covers. ``refusal``, when given, is why
    the bound's own assumptions fail on the design scenarios: the design is then not
    certified whatever the voltages. ``sampled`` is the proof of :mod:`design.sampled`
    (None: no proof, so nothing is certified). ``joins`` are the join times of a shaped
    start (:mod:`design.start`), one per scenario; empty for the paper's step start.
    """
    limit = float(robot.voltage_limit)
    if voltage is not None:
        limit = min(limit, float(voltage))
    authority = axis_authority(robot)
    volts = np.asarray(need.voltage_needed)
    saturating = tuple(int(k) + 1 for k in np.flatnonzero(volts > limit))
    limiting = tuple(
        AXES[i] for i in range(3) if need.demand[i] > authority[i] and need.demand[i] > 0.0
    )
    where = ", ".join(scenarios)
    if joins:
        where += " with the shaped start (joined by " + ", ".join(f"{t:.3g}" for t in joins) + " s)"
    if refusal is None and sampled is None:
        refusal = "no sampled-data proof for this design"
    if refusal is not None:
        return Certificate(
            False, f"not certified: {refusal}", tuple(volts.tolist()), limit,
            authority, need.demand, saturating, limiting, tuple(scenarios), refused=True,
        )  # fmt: skip
    if not saturating and sampled is not None:
        steady = ", ".join(f"{v:.3g}" for v in sampled.steady_error)
        reason = (
            f"certified ({bound} bound, {sampled.timing}): for every plant of the box with "
            f"loads within its bounds, on {where} from the initial pose over the scenario, "
            f"|s_k| <= Phi at every sample and |e| <= {steady} (m, m, rad) in the last "
            f"{STEADY_WINDOW:g} s; worst wheel {np.max(volts):.3g} V of {limit:g} V"
        )
        return Certificate(
            True, reason, tuple(volts.tolist()), limit, authority, need.demand, (), limiting,
            tuple(scenarios),
        )  # fmt: skip
    wheel = int(np.argmax(volts))
    if limiting:
        axis = AXES.index(limiting[0])
        culprit = (
            f"axis {AXES[axis]} may ask {need.demand[axis]:.4g} {_UNITS[axis]}, the drives give "
            f"{authority[axis]:.4g} {_UNITS[axis]} at rest"
        )
    else:
        culprit = f"feedforward alone {need.feedforward[wheel]:.3g} V"
    reason = (
        f"not certified: the drives saturate (wheel {wheel + 1} may need up to "
        f"{volts[wheel]:.4g} V (worst case over the box) of {limit:g} V on "
        f"{need.worst_scenario} at t = {need.worst_time:.3g} s; {culprit})"
    )
    return Certificate(
        False, reason, tuple(volts.tolist()), limit, authority, need.demand, saturating, limiting,
        tuple(scenarios),
    )  # fmt: skip
