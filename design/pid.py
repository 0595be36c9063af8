"""The well-tuned PID of eq. (36) that ISMC is compared with.

The PID ``U = -K_p e - K_d e' - K_i int e`` (eq. (36)) on the double
integrator of eq. (34) has the closed loop ``p^3 + K_d p^2 + K_p p + K_i``.
We place it at ``(p + alpha omega_n)(p^2 + 2 zeta omega_n p + omega_n^2)``,
where ``omega_n = sqrt(K_p)`` and ``zeta = K_d / (2 sqrt(K_p))`` are those of
the ISMC's PD part (eq. (47)), whatever spec form produced it:

* ``K_d = (2 zeta + alpha) omega_n``,
* ``K_p = (1 + 2 zeta alpha) omega_n^2``,
* ``K_i = alpha omega_n^3``.

``control.acker`` on the plant augmented with ``int e`` does the placement;
the closed form is the test oracle. ``alpha = 1`` (the default, as in
``Gains.default()``: ``K_p = 300``, ``K_i = 1000``, ``K_d = 30`` at
``omega_n = 10``, ``zeta = 1``) puts the integral pole on the PD poles' circle.

Why the comparison is fair
--------------------------
* The same dominant closed-loop poles as the nominal ISMC error dynamics
  ``e'' + K_d e' + K_p e = 0`` (``docs/paper_equations.md``): the same nominal
  transient speed and damping, so neither controller wins by being faster.
* Integral action in both: the PID rejects constant perturbations through
  ``K_i``, the ISMC through the integral in its surface (eq. (49)).
* The same sample rate, the same computation delay and the same margin floor
  (:data:`design.loop_checks.MIN_PHASE_MARGIN_DEG`, :data:`design.loop_checks.MIN_GAIN_MARGIN`)
  are checked for both.

What remains different, and is the point of the comparison: inside its
boundary layer the ISMC is itself a PID (``AxisGains.equivalent_pid``) whose
third pole sits at ``rho / Phi = kappa / T_s`` (100 rad/s at 1 kHz), far above
``alpha omega_n``; the switching gain buys that stiffness against the
bounded perturbation, with margins reported by ``omni-toolbox tune``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["pid_gains"]


def pid_gains(kp: float, kd: float, *, alpha: float = 1.0) -> tuple[float, float, float]:
    """``(K_p, K_i, K_d)`` of eq. (36) from the PD gains of eq. (47) (module docstring)."""
    import control

    omega_n = math.sqrt(kp)
    zeta = kd / (2.0 * omega_n)
    poles = np.roots(np.polymul([1.0, alpha * omega_n], [1.0, 2.0 * zeta * omega_n, omega_n**2]))
    # States [int e, e, e']: d/dt int e = e, e'' = U.
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    b = np.array([[0.0], [0.0], [1.0]])
    # 12 significant digits drop Ackermann's round-off (300.0000000000008 -> 300).
    ki, kp_pid, kd_pid = (float(f"{g:.12g}") for g in np.ravel(control.acker(a, b, poles)).real)
    return kp_pid, ki, kd_pid
