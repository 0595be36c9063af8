"""PD design specs and the gains ``(K_p, K_d)`` of eq. (47) each one gives.

Every spec is a frozen dataclass validated on construction; :func:`pd_gains`
turns it into the gains of the loop ``L = (K_d s + K_p)/s^2`` (the PD on the
double integrator of eq. (46)), whose closed loop is
``p^2 + K_d p + K_p`` (equations.md: the nominal ISMC error obeys
``e'' + K_d e' + K_p e = 0``). python-control does the work:

* :class:`PoleSpec` ``(omega_n, zeta)``: Ackermann's formula ``control.acker``
  places the poles of ``p^2 + 2 zeta omega_n p + omega_n^2`` (``control.place``
  refuses the repeated poles of ``zeta = 1``).
* :class:`TransientSpec` ``(settling time, overshoot)`` of the error response
  from a unit initial error at rest, ``e(0) = 1, e'(0) = 0``. That response is
  ``1 - y`` with ``y`` the step response of ``K_p/(p^2 + K_d p + K_p)``, so
  ``control.step_info`` of that system measures it (2 % settling band; the
  overshoot is how far ``e`` crosses below zero, in percent). The damping
  follows from the overshoot (``zeta = -ln(OS)/sqrt(pi^2 + ln^2 OS)``, or 1 for
  no overshoot) and ``omega_n`` from the settling time of the normalised
  system measured by ``step_info`` (settling time scales as ``1/omega_n``).
* :class:`LQRSpec` ``(Q, R)``: ``control.lqr`` on eq. (46) with
  ``Q = diag(q_e, q_de)``, ``R = r``; closed form
  ``K_p = sqrt(q_e/r)``, ``K_d = sqrt(q_de/r + 2 sqrt(q_e/r))``.
* :class:`LoopSpec` ``(crossover, phase margin)`` of ``L``:
  ``|L(j w_c)| = 1`` and ``PM = atan(K_d w_c / K_p)`` give
  ``K_p = w_c^2 cos PM``, ``K_d = w_c sin PM``; ``|L(j w)|`` decreases
  monotonically, so the crossover is unique.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from omni_toolbox.exceptions import SpecError

__all__ = ["LQRSpec", "LoopSpec", "PDSpec", "PoleSpec", "TransientSpec", "pd_gains"]

_STEP_SAMPLES = 20001


def _positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SpecError(f"{name} must be a real number, got {value!r}")
    number = float(value)
    ok = math.isfinite(number) and (number > 0.0 or (allow_zero and number == 0.0))
    if not ok:
        raise SpecError(
            f"{name} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {value!r}"
        )
    return number


@dataclass(frozen=True, slots=True)
class PoleSpec:
    """Closed-loop ``p^2 + 2 zeta omega_n p + omega_n^2``: ``omega_n`` rad/s, ``zeta`` > 0."""

    omega_n: float
    zeta: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "omega_n", _positive("omega_n", self.omega_n))
        object.__setattr__(self, "zeta", _positive("zeta", self.zeta))

    def to_dict(self) -> dict[str, Any]:
        """Provenance for the gains file."""
        return {"method": "poles", "omega_n": self.omega_n, "zeta": self.zeta}


@dataclass(frozen=True, slots=True)
class TransientSpec:
    """Error response from ``e(0) = 1`` at rest: 2 % settling time in s, overshoot in percent."""

    settling_time: float
    overshoot: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "settling_time", _positive("settling_time", self.settling_time))
        overshoot = _positive("overshoot", self.overshoot, allow_zero=True)
        if overshoot >= 100.0:
            raise SpecError(f"overshoot must be a percentage in [0, 100), got {self.overshoot!r}")
        object.__setattr__(self, "overshoot", overshoot)

    def to_dict(self) -> dict[str, Any]:
        """Provenance for the gains file."""
        return {
            "method": "transient",
            "settling_time": self.settling_time,
            "overshoot_percent": self.overshoot,
        }


@dataclass(frozen=True, slots=True)
class LQRSpec:
    """LQR weights: ``Q = diag(q_e, q_de)`` on ``[e, e']`` (``q_e > 0``), ``R = r > 0`` on ``U``."""

    q_e: float
    q_de: float
    r: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "q_e", _positive("lqr_q[0] (weight on e)", self.q_e))
        object.__setattr__(
            self, "q_de", _positive("lqr_q[1] (weight on e')", self.q_de, allow_zero=True)
        )
        object.__setattr__(self, "r", _positive("lqr_r", self.r))

    def to_dict(self) -> dict[str, Any]:
        """Provenance for the gains file."""
        return {"method": "lqr", "lqr_q": [self.q_e, self.q_de], "lqr_r": self.r}


@dataclass(frozen=True, slots=True)
class LoopSpec:
    """Crossover ``w_c`` rad/s and phase margin in degrees, in (0, 90), of ``(K_d s + K_p)/s^2``."""

    crossover: float
    phase_margin: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "crossover", _positive("crossover", self.crossover))
        margin = _positive("phase_margin", self.phase_margin)
        if margin >= 90.0:
            raise SpecError(
                f"phase_margin must be in (0, 90) deg for (K_d s + K_p)/s^2, got {margin!r}"
            )
        object.__setattr__(self, "phase_margin", margin)

    def to_dict(self) -> dict[str, Any]:
        """Provenance for the gains file."""
        return {
            "method": "loop",
            "crossover": self.crossover,
            "phase_margin_deg": self.phase_margin,
        }


PDSpec = PoleSpec | TransientSpec | LQRSpec | LoopSpec
"""Any one of the four spec forms."""


def _plant() -> tuple[np.ndarray, np.ndarray]:
    return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])


def _place(omega_n: float, zeta: float) -> tuple[float, float]:
    import control

    a, b = _plant()
    poles = np.roots([1.0, 2.0 * zeta * omega_n, omega_n**2])
    gain = np.ravel(control.acker(a, b, poles)).real
    # 12 significant digits drop Ackermann's round-off.
    return float(f"{gain[0]:.12g}"), float(f"{gain[1]:.12g}")


def _zeta_from_overshoot(overshoot_percent: float) -> float:
    if overshoot_percent == 0.0:
        return 1.0
    log = math.log(overshoot_percent / 100.0)
    return -log / math.sqrt(math.pi**2 + log**2)


def normalised_settling_time(zeta: float) -> float:
    """2 % settling time of ``1/(p^2 + 2 zeta p + 1)`` (``omega_n = 1``), s, by ``step_info``."""
    import control

    system = control.tf([1.0], [1.0, 2.0 * zeta, 1.0])
    horizon = 12.0 / min(zeta, 1.0) + 12.0 * zeta
    times = np.linspace(0.0, horizon, _STEP_SAMPLES)
    return float(control.step_info(system, T=times, SettlingTimeThreshold=0.02)["SettlingTime"])


def pd_gains(spec: PDSpec) -> tuple[float, float]:
    """``(K_p, K_d)`` of eq. (47) for ``spec`` (module docstring)."""
    import control

    if isinstance(spec, PoleSpec):
        return _place(spec.omega_n, spec.zeta)
    if isinstance(spec, TransientSpec):
        zeta = _zeta_from_overshoot(spec.overshoot)
        return _place(normalised_settling_time(zeta) / spec.settling_time, zeta)
    if isinstance(spec, LQRSpec):
        a, b = _plant()
        gain, _, _ = control.lqr(a, b, np.diag([spec.q_e, spec.q_de]), [[spec.r]])
        gain = np.ravel(gain)
        return float(gain[0]), float(gain[1])
    if isinstance(spec, LoopSpec):
        margin = math.radians(spec.phase_margin)
        return spec.crossover**2 * math.cos(margin), spec.crossover * math.sin(margin)
    raise SpecError(f"spec must be one of PoleSpec, TransientSpec, LQRSpec, LoopSpec, got {spec!r}")
