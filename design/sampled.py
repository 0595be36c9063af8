"""The sampled-data certificate of the boundary layer: ``|s_k| <= Phi``, errors and volts, proven.

This is the step that makes "certified" true (``docs/certificate.md`` walks through
it). It bounds, for **every plant of the uncertainty box**, every load within its
bounds, ideal sensing and the timing of :data:`TIMING`, on each design scenario
from its initial pose over its duration:

* ``|s_k|`` at every sample (so a ``Phi`` above it keeps the law linear),
* ``|e(t)|`` at every time, and over the last second,
* every wheel's ``|u_k|`` (so the drives do not saturate).

The loop, exactly as the controller and the plant run it
----------------------------------------------------------
Inside the layer (``|s_k| <= Phi``) the law of eq. (52) is linear,
``U_k = -K_p e_k - K_d e'_k - g s_k`` with ``g = rho / Phi = kappa / T_s``, which does
not depend on ``Phi``. The surface is the controller's own, eq. (49) with the
rectangle-rule integral ``z_{k+1} = z_k + T_s e_k``:
``s_k = e'_k + K_d e_k + K_p z_k - s_0`` and ``s_0 = e'(0) + K_d e(0)``. Eq. (35) with
the nominal model, held over the sample, and the plant of :mod:`design.plant_cells`
give on each axis, for ``t`` in ``[t_k, t_k + T_s)``,

.. math::

    e'' = -a e'(t) + r (U_k + \\hat a e'_k) + w(t),\\qquad
    w = P_{des}''(t) - r P_{des,k}'' + a P_{des}'(t) - r \\hat a P_{des,k}'
        - h F - \\text{rotation}

(the nominal back-EMF compensation ``hat a e'_k`` is held; the plant's damping acts all
through the sample). For the centre ``(r_0, a_0)`` of a cell this is a linear system
with the held input ``r_0 v_k + w_bar_k``, ``v_k = U_k + hat a e'_k`` and
``w_bar_k = (1 - r_0) P''_{des,k} + (a_0 - r_0 hat a) P'_{des,k}``; its ZOH
discretisation (Van Loan) closed with the law is ``x_{k+1} = F x_k + b u_k`` on
``x = [z, e, e']``. Everything else is a disturbance ``d(t)`` with a proven bound
``D_k`` per sample:

* the load: ``h_max |F|``;
* the reference within the sample (:mod:`design.intersample`):
  ``|P''(t) - P''_k| + a_0 |P'(t) - P'_k|``;
* the cell: ``delta_r |P''_k + hat a P'_k| + delta_a (|P'_k| + |P'(t) - P'_k|)`` and
  ``delta_r |v_k| + delta_a sup|e'(t)|``;
* the heading turning while the command is held (x, y only):
  ``|(R(Delta theta) - I) q| <= |Delta theta| ||q_xy||``, ``Delta theta <= T_s
  (|theta_des'| + sup|e_theta'|)``, with ``q = P''_k + hat a P'_k - v_k`` the command.

Within a sample ``|e'(t)| <= |e'_k| + T_s (r_0 |v_k| + |w_bar_k| + D_k)`` (``a_0 >= 0``).

Bounds, time-resolved
---------------------
The known part (initial error, held reference, centre plant) is simulated exactly
at the samples. The disturbance adds at most ``sum_{j<k} |C F^{k-1-j}| b D_j`` to
each output ``C x`` (``b >= 0`` elementwise for ``a_0 >= 0``; the triangle inequality
over the sample's integral), by FFT convolution over the scenario. ``D_k`` depends
on the bounds of the samples before ``k`` (strictly causal) and of sample ``k``'s own
``theta`` axis (which has no rotation term): the bound is the fixed point of this
map, found by iteration and then **verified**: ``D* = (1 + 10^-3) D`` must satisfy
``map(D*) <= D*`` elementwise. Then, by induction over ``k``, the true disturbance
never exceeds ``D*`` and every output stays within its bound, as long as the law is
linear, which the bounds themselves show (``|s_k| <= Phi``, no wheel above its
limit, ``|e_theta| < pi`` so the wrap of the heading error never acts). A map that
does not settle (the cells' deviations are too large for the loop's gain) is a
:class:`~omni_toolbox.exceptions.SpecError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from design.certificate import VoltageNeed, _band_peak
from design.intersample import intersample_bounds
from design.plant_cells import MAX_CELLS, LayoutResidual, layout_residual, plant_cells
from design.sampled_loop import ROUNDOFF, Loop, Spectrum, sampled_loop
from design.transient import STEADY_WINDOW, ScenarioSamples
from omni_toolbox import model
from omni_toolbox.exceptions import SpecError
from omni_toolbox.params import RobotParams
from omni_toolbox.trajectories import Reference
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = ["CELL_SAMPLE_BUDGET", "MAX_PROOF_SAMPLES", "TIMING", "SampledBound", "sampled_bound"]

Array = npt.NDArray[np.float64]

TIMING = "no computation delay (each command acts from the sample it was computed at)"
"""The timing the certificate covers: the simulator's (:mod:`omni_toolbox.simulate`)."""

_INFLATE = 1e-3
"""Relative inflation of the fixed point before it is verified."""
_ITERATIONS = 200

MAX_PROOF_SAMPLES = 100_000
"""Most samples per design scenario the proof runs over (25 kHz over the paper's 4 s)."""

CELL_SAMPLE_BUDGET = 650_000
"""Grid cells per side are cut to ``sqrt(budget / samples)`` (at most
:data:`~design.plant_cells.MAX_CELLS`): memory and time grow with cells times samples.
Fewer cells give a sound but looser bound."""
_S, _E, _DE, _V = range(4)  # outputs of the loop: s, e, e', v


@dataclass(frozen=True, slots=True)
class SampledBound:
    """What the sampled certificate proves (module docstring); per axis x, y, theta."""

    surface: tuple[float, float, float]
    """``max_k |s_k|``: any ``Phi`` at or above it keeps the law linear, m/s or rad/s."""
    surface_known: tuple[float, float, float]
    """Its centre-plant part (initial error, held reference), m/s or rad/s."""
    error_peak: tuple[float, float, float]
    """``max_t |e(t)|`` over the scenarios (the initial error included), m or rad."""
    steady_error: tuple[float, float, float]
    """``max |e(t)|`` over the last :data:`~design.transient.STEADY_WINDOW` s, m or rad."""
    need: VoltageNeed
    """Worst-case wheel voltages, in every sample (``s(0) = 0`` counts)."""
    cells: tuple[int, int]
    """Cells of the ``xy`` and ``theta`` plants (:mod:`design.plant_cells`)."""
    timing: str = TIMING


@dataclass(frozen=True, slots=True, eq=False)
class _Axis:
    """One axis of one scenario: the known response and what the disturbance bound needs."""

    loop: Loop
    known: Array
    """``[s, e, e', v]`` of the centre plants, (C, N, 4)."""
    held: Array
    """``|w_bar_k|``, (C, N)."""
    base: Array
    """The state-independent part of ``D_k``, (C, N)."""
    command: Array
    """``P''_k + hat a P'_k``, (N,)."""
    magnitude: Spectrum
    """``|C F^m| b``, (C, N, 4)."""
    size: Array
    """``|known|``, (C, N, 4)."""
    order: Array
    """``|q|`` of the centre plants, ``|P''_k + hat a P'_k - v_k|``, (C, N)."""
    speed: Array
    """``|P'_des,k|`` and its bound over the sample, ``|P'_k| + |P'(t) - P'_k|``, (2, N)."""


def _axis(
    loop: Loop,
    acceleration: Array,
    velocity: Array,
    start: tuple[float, float],
    load: float,
    variation: tuple[Array, Array],
    sample_time: float,
) -> _Axis:
    cells = loop.cells
    a_hat = cells.nominal_damping
    r0, a0 = cells.ratio[:, None], cells.damping[:, None]
    error, rate = start
    s0 = rate + loop.kd * error
    held = (1.0 - r0) * acceleration + (a0 - r0 * a_hat) * velocity  # (C, N)
    drive = r0 * loop.gain * s0 + held
    count = acceleration.size
    rows = loop.rows[:, :count]
    known = rows[..., 1] * error + rows[..., 2] * rate + loop.signed.delayed(drive)
    known[..., _S] -= s0
    known[..., _V] += loop.gain * s0
    d_acc, d_vel = variation
    command = acceleration + a_hat * velocity
    base = (
        cells.inverse_mass * load
        + d_acc
        + a0 * d_vel
        + cells.ratio_deviation[:, None] * np.abs(command)
        + cells.damping_deviation[:, None] * (np.abs(velocity) + d_vel)
    )
    # The FFT's round-off in the known part (~1e-13 of its largest value), rounded up.
    size = np.abs(known) + ROUNDOFF * np.max(np.abs(known), axis=1, keepdims=True)
    order = np.abs(command - known[..., _V]) + (size - np.abs(known))[..., _V]
    speed = np.stack([np.abs(velocity), np.abs(velocity) + d_vel])
    return _Axis(loop, known, np.abs(held), base, command, loop.magnitude, size, order, speed)


def _update(
    axes: Sequence[_Axis],
    bounds: Sequence[Array],
    setting: tuple[Array, LayoutResidual, float],
    *,
    every_output: bool,
) -> tuple[list[Array], list[Array]]:
    """The map ``D -> map(D)`` of the module docstring, and the outputs' bounds under ``D``.

    ``setting`` is the heading rate bound of the reference, the layout residual and
    ``T_s``. The map needs only the bounds of ``e'`` and ``v``; ``every_output`` adds
    ``s`` and ``e``. What couples the axes within a sample (the heading turning, the
    layout residual) is bounded with ``D`` itself, the candidate: the verification
    (strict) then closes the argument within the sample by continuity of ``e'``.
    """
    yaw, residual, sample_time = setting
    which = slice(None) if every_output else slice(_DE, _V + 1)
    deviations = [
        axis.magnitude.deviation(bound, which) for axis, bound in zip(axes, bounds, strict=True)
    ]
    # Columns of the deviations: e' and v (and s, e first when every output is asked).
    rate_column, volt_column = (_DE, _V) if every_output else (0, 1)
    volts, rates, rate_sup = [], [], []
    for axis, dev, bound in zip(axes, deviations, bounds, strict=True):
        r0 = axis.loop.cells.ratio[:, None]
        volts.append(axis.size[..., _V] + dev[..., volt_column])
        rates.append(axis.size[..., _DE] + dev[..., rate_column])
        rate_sup.append(rates[-1] + sample_time * (r0 * volts[-1] + axis.held + bound))
    # |P'_j| at the sample and over it, every cell of axis j: (3, N) each.
    speed_now = np.array([a.speed[0] + np.max(r, axis=0) for a, r in zip(axes, rates, strict=True)])
    speed_sup = np.array(
        [a.speed[1] + np.max(r, axis=0) for a, r in zip(axes, rate_sup, strict=True)]
    )
    held = residual.nominal @ speed_now  # |E_hat P'_k| per axis, the compensation's residual
    turn = sample_time * (yaw + np.max(rate_sup[2], axis=0))  # |Delta theta| over the sample
    planar = np.hypot(
        axes[0].order + deviations[0][..., volt_column],
        axes[1].order + deviations[1][..., volt_column],
    )
    new: list[Array] = []
    for index, axis in enumerate(axes):
        cells = axis.loop.cells
        r0, dr = cells.ratio[:, None], cells.ratio_deviation[:, None]
        da = cells.damping_deviation[:, None]
        total = (
            axis.base
            + dr * volts[index]
            + da * (rates[index] + sample_time * (r0 * volts[index] + axis.held))
        )
        total = total + residual.plant[index] @ speed_sup  # E(theta) P'(t)
        if index < 2:
            total = total + (r0 + dr) * (turn * planar + held[0] + held[1])
        else:
            total = total + (r0 + dr) * held[2]
        new.append(total / (1.0 - da * sample_time))
    outputs = (
        [axis.size + dev for axis, dev in zip(axes, deviations, strict=True)]
        if every_output
        else []
    )
    return new, outputs


def _fixed_point(
    axes: Sequence[_Axis], setting: tuple[Array, LayoutResidual, float]
) -> tuple[list[Array], list[Array]]:
    """The verified fixed point ``D*`` and the outputs' bounds under it (module docstring)."""
    bounds = [np.zeros_like(axis.base) for axis in axes]
    for _ in range(_ITERATIONS):
        new, _ = _update(axes, bounds, setting, every_output=False)
        change = max(
            float(np.max(np.abs(n - b), initial=0.0)) for n, b in zip(new, bounds, strict=True)
        )
        size = max(float(np.max(n, initial=0.0)) for n in new)
        bounds = new
        if not math.isfinite(size) or size > 1e12:
            break
        if change <= 0.1 * _INFLATE * size:
            inflated = [b * (1.0 + _INFLATE) + _INFLATE * 1e-12 for b in bounds]
            check, outputs = _update(axes, inflated, setting, every_output=True)
            if all(np.all(c < i) for c, i in zip(check, inflated, strict=True)):
                return inflated, outputs
    raise SpecError(
        "the certificate's bound of the plants' deviation from the cell centres does not "
        "settle (the box is too wide for this loop gain); use less uncertainty, a smaller "
        "kappa or a lower bandwidth"
    )


def sampled_bound(
    robot: RobotParams,
    uncertainty: UncertaintySpec,
    pd: Sequence[tuple[float, float]],
    *,
    sample_time: float,
    kappa: float,
    cases: Sequence[ScenarioSamples],
) -> SampledBound:
    """The certificate's bounds for the design scenarios ``cases`` (module docstring)."""
    counts = [math.floor(c.scenario.duration / sample_time + 1e-9) + 1 for c in cases]
    longest = max(counts)
    if longest > MAX_PROOF_SAMPLES:
        raise SpecError(
            f"the sampled proof runs over at most {MAX_PROOF_SAMPLES:,} samples per design "
            f"scenario, and {max(cases, key=lambda c: c.scenario.duration).scenario.name} has "
            f"{longest:,} at {1.0 / sample_time:g} Hz; certify at a lower --sample-rate"
        )
    side = max(1, min(MAX_CELLS, math.isqrt(CELL_SAMPLE_BUDGET // longest)))
    xy, theta = plant_cells(robot, uncertainty, max_side=side)
    spread = max(float(np.max(c.damping_deviation)) for c in (xy, theta)) * sample_time
    if spread >= 0.5:  # the intersample bound divides by 1 - delta_a T_s
        raise SpecError(
            f"the plants' damping spread times T_s is {spread:.3g} (>= 0.5): the sampled "
            "proof needs a narrower box or a higher sample rate"
        )
    residual = layout_residual(robot, uncertainty)
    built: dict[tuple[int, float, float], Loop] = {}
    loops = []
    for i in range(3):
        cells = xy if i < 2 else theta
        key = (id(cells), pd[i][0], pd[i][1])  # x and y share theirs when their gains agree
        if key not in built:
            built[key] = sampled_loop(cells, pd[i][0], pd[i][1], sample_time, kappa, longest)
        loops.append(built[key])
    loads = (uncertainty.force, uncertainty.force, uncertainty.torque)
    surface, known_peak = np.zeros(3), np.zeros(3)
    peak, steady = np.zeros(3), np.zeros(3)
    needs = []
    for case, count in zip(cases, counts, strict=True):
        times = np.arange(count, dtype=np.float64) * sample_time
        ref = case.scenario.trajectory.evaluate(times)
        moves = intersample_bounds(case.scenario.trajectory, times, sample_time)
        axes = [
            _axis(
                loops[i],
                ref.acceleration[:, i],
                ref.velocity[:, i],
                (float(case.error[i]), float(case.rate[i])),
                loads[i],
                (moves.acceleration[:, i], moves.velocity[:, i]),
                sample_time,
            )
            for i in range(3)
        ]
        bounds, outputs = _fixed_point(axes, (moves.yaw_rate, residual, sample_time))
        for i in range(3):
            out = outputs[i]
            surface[i] = max(surface[i], float(np.max(out[..., _S])))
            known_peak[i] = max(known_peak[i], float(np.max(np.abs(axes[i].known[..., _S]))))
            r0 = axes[i].loop.cells.ratio[:, None]
            rate_sup = out[..., _DE] + sample_time * (r0 * out[..., _V] + axes[i].held + bounds[i])
            error = np.max(out[..., _E] + sample_time * rate_sup, axis=0)  # (N,), every t
            peak[i] = max(peak[i], float(np.max(error)))
            # Every sample whose hold interval reaches into the last second of the scenario.
            window = times + sample_time > case.scenario.duration - STEADY_WINDOW
            steady[i] = max(steady[i], float(np.max(error[window])))
        if float(np.max(np.max(outputs[2][..., _E], axis=0))) >= math.pi:
            raise SpecError(
                f"{case.scenario.name}: the heading error may reach pi, where its wrap acts; "
                "the certificate does not cover it"
            )
        needs.append(_voltage(robot, case.scenario.name, (times, ref), axes, outputs, residual))
    return SampledBound(
        surface=_triple(surface),
        surface_known=_triple(known_peak),
        error_peak=_triple(peak),
        steady_error=_triple(steady),
        need=_worst(needs),
        cells=(xy.count, theta.count),
    )


def _voltage(
    robot: RobotParams,
    name: str,
    reference: tuple[Array, Reference],
    axes: Sequence[_Axis],
    outputs: Sequence[Array],
    residual: LayoutResidual,
) -> VoltageNeed:
    """Worst-case ``|u|`` per wheel over the scenario (module docstring of design.certificate).

    ``u = M R(theta_k)^T q_k`` with ``q`` the command of each axis. Per ``xy`` cell the
    centre's ``q_x, q_y`` and their deviations; ``q_theta`` and the heading over the
    interval the ``theta`` cells allow: ``|m . R^T q|`` is ``A cos + B sin + C`` in the
    heading, largest on its band in closed form (:func:`design.certificate._band_peak`),
    affine in ``C`` (extremes at the interval's ends). The nominal compensation's layout
    residual ``E_hat(theta_k) P'_k`` (zero for a balanced layout) widens each ``q``.
    """
    times, ref = reference
    allocation = model.input_allocation(robot, 0.0)  # (n, 3): M
    q = [axis.command - axis.known[..., _V] for axis in axes]  # (C, N) centre commands
    speed_now = np.array(
        [a.speed[0] + np.max(o[..., _DE], axis=0) for a, o in zip(axes, outputs, strict=True)]
    )
    held = residual.nominal @ speed_now  # (3, N)
    dev = [
        out[..., _V] - np.abs(axis.known[..., _V]) + held[i]
        for i, (axis, out) in enumerate(zip(axes, outputs, strict=True))
    ]
    q_theta_low = np.min(q[2] - dev[2], axis=0)
    q_theta_high = np.max(q[2] + dev[2], axis=0)
    heading_error_low = np.min(
        axes[2].known[..., _E] - (outputs[2][..., _E] - np.abs(axes[2].known[..., _E])), axis=0
    )
    heading_error_high = np.max(
        axes[2].known[..., _E] + (outputs[2][..., _E] - np.abs(axes[2].known[..., _E])), axis=0
    )
    heading = ref.pose[:, 2]
    centre = heading - 0.5 * (heading_error_low + heading_error_high)
    half = 0.5 * (heading_error_high - heading_error_low)
    spread = np.hypot(dev[0], dev[1])  # (C, N)
    volts = np.zeros((q[0].shape[0], q[0].shape[1], allocation.shape[0]))
    for wheel, (mx, my, mt) in enumerate(allocation):
        cos_part = mx * q[0] + my * q[1]
        sin_part = mx * q[1] - my * q[0]
        ends = [
            _band_peak(cos_part, sin_part, mt * value, centre, half)
            for value in (q_theta_low, q_theta_high)
        ]
        volts[..., wheel] = np.maximum(*ends) + math.hypot(mx, my) * spread
    per_sample = np.max(volts, axis=0)  # (N, n)
    feedforward_q = [axis.command for axis in axes]
    ff = np.zeros(allocation.shape[0])
    for wheel, (mx, my, mt) in enumerate(allocation):
        c, s = np.cos(heading), np.sin(heading)
        value = (mx * c - my * s) * feedforward_q[0] + (mx * s + my * c) * feedforward_q[1]
        ff[wheel] = float(np.max(np.abs(value + mt * feedforward_q[2])))
    demand = [float(np.max(np.abs(qq) + dd)) for qq, dd in zip(q, dev, strict=True)]
    flat = int(np.argmax(np.max(per_sample, axis=1)))
    return VoltageNeed(
        voltage_needed=tuple(float(v) for v in np.max(per_sample, axis=0)),
        feedforward=tuple(float(v) for v in ff),
        demand=(demand[0], demand[1], demand[2]),
        worst_scenario=name,
        worst_time=float(times[flat]),
    )


def _worst(needs: Sequence[VoltageNeed]) -> VoltageNeed:
    """The needs of several scenarios together: the largest of each figure."""
    volts = np.max([n.voltage_needed for n in needs], axis=0)
    worst = max(needs, key=lambda n: max(n.voltage_needed))
    return VoltageNeed(
        voltage_needed=tuple(float(v) for v in volts),
        feedforward=tuple(float(v) for v in np.max([n.feedforward for n in needs], axis=0)),
        demand=_triple(np.max([n.demand for n in needs], axis=0)),
        worst_scenario=worst.worst_scenario,
        worst_time=worst.worst_time,
    )


def _triple(values: Array) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))
