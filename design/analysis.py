"""Analysis of one axis loop with python-control: poles, damping, margins, transient.

Everything here is measured by python-control on the systems of
:mod:`design.plant`: ``poles`` and ``damp`` of the closed loops
``feedback(L, 1)``, ``stability_margins`` of the loop gains ``L`` in
continuous time and sampled with the computation delay, ``bandwidth`` of the
complementary sensitivity and ``step_info`` of the error response.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from design.plant import continuous_loop, discrete_loop
from omni_toolbox.exceptions import DesignError

__all__ = ["LoopReport", "TransientReport", "analyse_loop", "error_transient", "l1_norm"]

Array = npt.NDArray[np.float64]
_SAMPLES = 4001
_L1_SAMPLES = 2001


@dataclass(frozen=True, slots=True)
class LoopReport:
    """One loop, continuous and sampled with one sample of delay (see :mod:`design.plant`).

    Margins are python-control's: ``gain_margin`` is a factor (``inf`` when
    the phase never crosses -180 deg), ``phase_margin_deg`` in degrees,
    ``crossover`` the gain-crossover frequency in rad/s.
    """

    poles_continuous: tuple[complex, ...]
    damping_continuous: tuple[float, ...]
    poles_discrete: tuple[complex, ...]
    damping_discrete: tuple[float, ...]
    """Of the discrete poles, as ``control.damp`` maps them to the s-plane."""
    gain_margin: float
    gain_margin_lower: float
    """Gain reduction below which the loop goes unstable (0 if none)."""
    phase_margin_deg: float
    crossover: float
    gain_margin_discrete: float
    gain_margin_lower_discrete: float
    phase_margin_discrete_deg: float
    crossover_discrete: float
    bandwidth: float
    """-3 dB bandwidth of the continuous ``L/(1 + L)``, rad/s."""

    @property
    def spectral_radius(self) -> float:
        """Largest ``|z|`` of the discrete closed loop; < 1 when stable."""
        return max(abs(p) for p in self.poles_discrete)


@dataclass(frozen=True, slots=True)
class TransientReport:
    """Error response from ``e(0) = 1``, ``e'(0) = 0`` (see :mod:`design.specs`)."""

    settling_time: float
    """2 % settling time, s, continuous time (``control.step_info``)."""
    overshoot_percent: float
    """How far ``e`` crosses below zero, percent of ``e(0)``."""
    settling_time_discrete: float
    """The same on the sampled loop with the delay, s."""
    overshoot_discrete_percent: float


def _margins(loop: Any) -> tuple[float, float, float, float]:
    """Upper and lower gain margins, phase margin (deg) and crossover of ``loop``.

    python-control's ``stability_margins(returnall=True)`` can report spurious
    crossings for sampled loops with several poles at ``z = 1`` (the PID's);
    each crossing is checked on the frequency response and kept only if
    ``|L| = 1`` (phase margins) or the phase is -180 deg (gain margins) there.
    The loops here are conditionally stable when they hold an integrator, so
    the gain margin has a lower (gain-reduction) part as well.
    """
    import control

    with warnings.catch_warnings():
        # python-control may fall back to its frequency-grid method for the
        # sampled PID loops and says so; every crossing is verified below.
        warnings.filterwarnings("ignore", message="stability_margins: Falling back")
        # Its state-space to transfer-function step leaves a ~1e-16 leading
        # numerator coefficient, which scipy flags; the crossings are verified below.
        warnings.filterwarnings("ignore", message="Badly conditioned filter coefficients")
        warnings.filterwarnings(
            "ignore", message="invalid value encountered", category=RuntimeWarning
        )
        gms, pms, _, wpcs, wgcs, _ = control.stability_margins(loop, returnall=True)

    def response(w: float) -> complex:
        point = np.exp(1j * w * loop.dt) if loop.isdtime(strict=True) else 1j * w
        return complex(np.ravel(loop(point))[0])

    def at_minus_180(w: float) -> bool:
        # A genuine crossing of the negative real axis, not a touch (the double
        # integrator's phase tends to -180 deg as w -> 0 without crossing it).
        below, above = response(0.99 * w), response(1.01 * w)
        return response(w).real < 0.0 and below.imag * above.imag < 0.0

    gain_candidates = [float(g) for g, w in zip(gms, wpcs, strict=True) if w > 0.0 and g > 1.0]
    gms = [g for g, w in zip(gms, wpcs, strict=True) if w > 0.0 and at_minus_180(w)]
    candidates = [(float(p), float(w)) for p, w in zip(pms, wgcs, strict=True) if w > 0.0]
    crossings = [(p, w) for p, w in candidates if abs(abs(response(w)) - 1.0) < 2e-2]
    # Should the check reject every candidate, keep them all: the smallest
    # phase margin is then a conservative answer, never a flattering one.
    crossings = crossings or candidates
    # As for the phase: no verified upper margin but candidates -> the smallest candidate.
    upper = min((float(g) for g in gms if g > 1.0), default=min(gain_candidates, default=math.inf))
    lower = max((float(g) for g in gms if g < 1.0), default=0.0)
    if not crossings:
        return upper, lower, math.inf, math.nan
    pm, wc = min(crossings)
    return upper, lower, float(pm), float(wc)


def _bandwidth(closed: Any) -> float:
    """The lowest ``w > 0`` where ``|T(j w)|`` is 3 dB below ``|T(0)|``, rad/s; inf if none.

    In closed form, not by ``control.bandwidth``: its search returned ``inf`` for PD loops
    whose magnitude first rises above ``|T(0)|`` (zeta = 1 near omega_n = 3). With
    ``T = N/D``, ``|T(j w)|^2 = 10^(-3/10) |T(0)|^2`` is the polynomial ``|N(j w)|^2 =
    10^(-3/10) |T(0)|^2 |D(j w)|^2`` in ``w^2``; its smallest positive real root is the point. A
    response that never falls 3 dB (no such root) has no finite bandwidth: inf, which
    :mod:`design.loop_checks` rejects as too fast for the sample rate.
    """
    numerator = np.atleast_1d(np.squeeze(closed.num[0][0])).astype(float)
    denominator = np.atleast_1d(np.squeeze(closed.den[0][0])).astype(float)
    # -3 dB exactly (10^(-3/20)), as control.bandwidth defines it, not 1/sqrt(2).
    level = abs(float(numerator[-1]) / float(denominator[-1])) ** 2 * 10.0 ** (-0.3)
    equation = np.polysub(_magnitude_squared(numerator), level * _magnitude_squared(denominator))
    roots = np.roots(np.trim_zeros(equation, "f")) if np.any(equation) else np.array([])
    real = roots.real[
        (np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots))) & (roots.real > 0.0)
    ]
    if real.size == 0:
        return math.inf
    bandwidth = float(np.sqrt(np.min(real)))
    gain = abs(complex(np.ravel(closed(1j * bandwidth))[0])) / abs(closed.dcgain())
    if not math.isclose(gain, 10.0 ** (-3.0 / 20.0), rel_tol=1e-6):
        raise DesignError(f"bandwidth {bandwidth:g} rad/s is not a -3 dB point (gain {gain:g})")
    return bandwidth


def _magnitude_squared(coefficients: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``|P(j w)|^2`` of the real polynomial ``P`` (highest power first), in powers of ``w^2``.

    ``P(j w) = E(w^2) + j w O(w^2)`` from its even and odd parts, so
    ``|P(j w)|^2 = E^2 + w^2 O^2``, with the signs of ``j^k`` folded into ``E`` and ``O``.
    """
    powers = coefficients[::-1]  # lowest power first
    even = np.array([powers[k] * (-1.0) ** (k // 2) for k in range(0, len(powers), 2)])
    odd = np.array([powers[k] * (-1.0) ** (k // 2) for k in range(1, len(powers), 2)])
    result = np.polynomial.polynomial.polymul(even, even)
    if odd.size:
        result = np.polynomial.polynomial.polyadd(
            result, np.concatenate([[0.0], np.polynomial.polynomial.polymul(odd, odd)])
        )
    return np.asarray(result[::-1], dtype=float)  # highest power first


@functools.lru_cache(maxsize=64)
def analyse_loop(kp: float, kd: float, ki: float, sample_time: float) -> LoopReport:
    """Poles, damping, margins and bandwidth of the PD (``ki = 0``) or PID loop."""
    import control

    loop_c = continuous_loop(kp, kd, ki)
    loop_d = discrete_loop(kp, kd, ki, sample_time)
    closed_c = control.feedback(loop_c, 1)
    closed_d = control.feedback(loop_d, 1)
    _, zeta_c, poles_c = control.damp(closed_c, doprint=False)
    _, zeta_d, poles_d = control.damp(closed_d, doprint=False)
    gm, gm_low, pm, wc = _margins(loop_c)
    gm_d, gm_low_d, pm_d, wc_d = _margins(loop_d)
    return LoopReport(
        poles_continuous=tuple(complex(p) for p in poles_c),
        damping_continuous=tuple(float(z) for z in zeta_c),
        poles_discrete=tuple(complex(p) for p in poles_d),
        damping_discrete=tuple(float(z) for z in zeta_d),
        gain_margin=gm,
        gain_margin_lower=gm_low,
        phase_margin_deg=pm,
        crossover=wc,
        gain_margin_discrete=gm_d,
        gain_margin_lower_discrete=gm_low_d,
        phase_margin_discrete_deg=pm_d,
        crossover_discrete=wc_d,
        bandwidth=_bandwidth(closed_c),
    )


def _horizon(kp: float, kd: float) -> float:
    slowest = min(abs(p.real) for p in np.roots([1.0, kd, kp]))
    return 12.0 / slowest


@functools.lru_cache(maxsize=64)
def error_transient(kp: float, kd: float, sample_time: float) -> TransientReport:
    """Settling time and overshoot of ``e`` from a unit initial error at rest, PD loop."""
    import control

    horizon = _horizon(kp, kd)
    times = np.linspace(0.0, horizon, _SAMPLES)
    info = control.step_info(control.tf([kp], [1.0, kd, kp]), T=times)
    closed_d = control.feedback(discrete_loop(kp, kd, 0.0, sample_time), 1)
    steps = math.ceil(horizon / sample_time)
    response = control.initial_response(
        closed_d, T=np.arange(steps + 1) * sample_time, X0=[1.0, 0.0, 0.0]
    )
    error = np.asarray(response.states)[0]  # the loop's output is K x; e is state 0
    outside = np.flatnonzero(np.abs(error) > 0.02)
    settled = 0.0 if outside.size == 0 else float((outside[-1] + 1) * sample_time)
    return TransientReport(
        settling_time=float(info["SettlingTime"]),
        overshoot_percent=float(info["Overshoot"]),
        settling_time_discrete=settled,
        overshoot_discrete_percent=float(max(0.0, -np.min(error)) * 100.0),
    )


@functools.lru_cache(maxsize=64)
def l1_norm(numerator: tuple[float, ...], denominator: tuple[float, ...]) -> float:
    """``int_0^inf |h(t)| dt`` of a strictly proper stable transfer function: its L-inf gain.

    The impulse response comes from ``control.impulse_response`` on a grid of
    24 slowest time constants; the trapezoid rule integrates it. Pass tuples
    (the result is cached).
    """
    import control

    slowest = min(abs(p.real) for p in np.roots(denominator))
    times = np.linspace(0.0, 24.0 / slowest, _L1_SAMPLES)
    response = control.impulse_response(control.tf(numerator, denominator), T=times)
    return float(np.trapezoid(np.abs(np.ravel(response.outputs)), times))
