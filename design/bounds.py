"""Switching gain ``rho`` and boundary layer ``Phi`` of eqs. (50)-(52) from ``delta``.

* ``rho = (1 + margin) delta + eta`` (eq. (51) needs ``rho > delta``).
* ``Phi`` meets two constraints:

  - the **sampled-data limit** ``T_s rho / Phi <= kappa``, with ``kappa`` in
    ``(0, 1)``: the loop has one sample of computation delay, and the rule for
    that timing (``kappa < 1``; ``< 2`` holds only without the delay) is stated
    once at :data:`omni_toolbox.gains.DEFAULT_KAPPA`. The input-gain ratio of
    the uncertain plant multiplies ``kappa``; the product must stay in the
    ringing-free range (:data:`MAX_EFFECTIVE_KAPPA`);
  - a **target ultimate error bound** (optional). With ``e(0) = e'(0) = 0``
    (so ``s(0) = 0``), ``e = h * s`` with ``h`` the impulse response of
    ``p/(p^2 + K_d p + K_p)`` (``docs/paper_equations.md``), so ``|s| <= Phi`` gives
    ``|e| <= ||h||_1 Phi`` at all times. ``Phi / K_d`` (the peak of
    ``|h(j w)|``, quoted in ``docs/paper_equations.md``) is the bound for sinusoids only;
    for ``zeta = 1``, ``||h||_1 = 2/(e omega_n)``, 47 % more than
    ``1/K_d = 1/(2 omega_n)``. We use ``||h||_1`` and report both.

``Phi`` is the smallest value the sampled-data limit allows,
``T_s rho / kappa``: the tightest error bound. When a target bound needs a
smaller ``Phi``, the two conflict and :func:`switching_bounds` raises
:class:`~omni_toolbox.exceptions.SpecError` saying what would resolve it: a
higher sample rate, less uncertainty (a smaller ``delta``), or a looser bound.
"""

from __future__ import annotations

from dataclasses import dataclass

from design.analysis import l1_norm
from omni_toolbox.exceptions import SpecError

__all__ = ["MAX_EFFECTIVE_KAPPA", "SwitchingBounds", "error_gains", "switching_bounds"]

MAX_EFFECTIVE_KAPPA = 0.25
"""Largest ``kappa`` times the largest input-gain ratio ``beta/beta_hat`` accepted.

The real plant's input gain scales the layer's loop gain: the delayed layer
``z^2 - z + kappa_eff`` keeps real roots up to 1/4 (no ringing in ``s``).
"""


@dataclass(frozen=True, slots=True)
class SwitchingBounds:
    """``delta``, ``rho``, ``Phi`` and what they guarantee, for one axis."""

    delta: float
    """Bound of ``|d|`` (eq. (51)), m/s^2 or rad/s^2."""
    rho: float
    """Switching gain (eq. (52)), same unit."""
    phi: float
    """Boundary layer (eq. (52)), m/s or rad/s."""
    kappa: float
    """``T_s rho / Phi``."""
    kappa_effective: float
    """``kappa`` times the largest input-gain ratio over the box."""
    error_bound: float
    """``||h||_1 Phi``: bound of ``|e|`` from rest on the reference, m or rad."""
    error_bound_peak: float
    """``Phi / K_d``: the sinusoidal peak-gain figure of ``docs/paper_equations.md``, m or rad."""
    velocity_error_bound: float
    """Bound of ``|e'|`` from rest on the reference, m/s or rad/s."""


def error_gains(kp: float, kd: float) -> tuple[float, float]:
    """L-inf gains from ``s`` to ``e`` and to ``e'`` (zero initial conditions).

    ``E = p S/(p^2 + K_d p + K_p)`` and
    ``E' = S - (K_d p + K_p) S/(p^2 + K_d p + K_p)``; the gains are
    ``||h||_1`` and ``1 + ||g||_1`` (:func:`design.analysis.l1_norm`).
    """
    to_error = l1_norm((1.0, 0.0), (1.0, kd, kp))
    to_rate = 1.0 + l1_norm((kd, kp), (1.0, kd, kp))
    return to_error, to_rate


def switching_bounds(
    delta: float,
    *,
    axis: str,
    unit: str,
    kp: float,
    kd: float,
    sample_time: float,
    kappa: float,
    margin: float,
    eta: float,
    gain_ratio: float,
    target_error: float | None = None,
) -> SwitchingBounds:
    """``rho`` and ``Phi`` of one axis (module docstring); ``unit`` is ``"m"`` or ``"rad"``."""
    rho = (1.0 + margin) * delta + eta
    to_error, to_rate = error_gains(kp, kd)
    phi = sample_time * rho / kappa
    if kappa * gain_ratio > MAX_EFFECTIVE_KAPPA:
        raise SpecError(
            f"axis {axis}: kappa {kappa:g} times the largest input-gain ratio {gain_ratio:.3g} "
            f"of the uncertainty box is {kappa * gain_ratio:.3g} > {MAX_EFFECTIVE_KAPPA}: the "
            "sampled boundary layer would ring; use a smaller kappa or less uncertainty"
        )
    if target_error is not None and to_error * phi > target_error:
        _conflict(
            axis,
            unit,
            rho,
            phi,
            target_error / to_error,
            to_error,
            sample_time,
            kappa,
            margin,
            eta,
            target_error,
        )
    return SwitchingBounds(
        delta=delta,
        rho=rho,
        phi=phi,
        kappa=kappa,
        kappa_effective=kappa * gain_ratio,
        error_bound=to_error * phi,
        error_bound_peak=phi / kd,
        velocity_error_bound=to_rate * phi,
    )


def _conflict(
    axis: str,
    unit: str,
    rho: float,
    phi_min: float,
    phi_max: float,
    to_error: float,
    sample_time: float,
    kappa: float,
    margin: float,
    eta: float,
    target: float,
) -> None:
    rate = rho / (kappa * phi_max)
    delta_max = (kappa * phi_max / sample_time - eta) / (1.0 + margin)
    delta_hint = (
        f"a delta <= {delta_max:.3g}" if delta_max > 0 else "no delta (eta alone is too large)"
    )
    raise SpecError(
        f"axis {axis}: the error bound {target:g} {unit} needs Phi <= {phi_max:.3g} but "
        f"T_s rho / Phi <= {kappa:g} needs Phi >= {phi_min:.3g} (rho = {rho:.3g}); resolve with "
        f"a sample rate >= {rate:.4g} Hz (at this rho), less uncertainty ({delta_hint}), or an "
        "error bound "
        f">= {to_error * phi_min:.3g} {unit}"
    )
