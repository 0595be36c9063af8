"""The control laws as CasADi SX expressions (eqs. (35)-(37), (47)-(52)).

Signals (column vectors): controller state ``x`` (``state_names(kind)``),
measured ``pose`` and ``velocity`` (3 each), ``ref = [P_des, P_des', P_des'']``
(9) and the law parameters ``p`` (:data:`~omni_toolbox.laws.LAW_PARAMETERS`).

* Error, eq. (30): ``e = P_des - P_w``, ``e' = P_des' - P_w'``, with the heading
  error wrapped to ``(-pi, pi]`` (:func:`heading_error`); the wrapped ``e`` is what
  the laws use everywhere: in ``U``, in the integral and in the ISMC's stored ``s0``.
* PD nominal part, eq. (47): ``U_0 = -K_p e - K_d e'``.
* ISMC, eqs. (49), (52): ``s = e' + K_d e + K_p int e - s0`` and
  ``U = U_0 - rho sat(s / Phi)``; ``Phi = 0`` gives ``sgn`` (eq. (50)), because
  ``sat(s / max(Phi, DBL_MIN))`` equals ``sgn(s)`` then.
* PID, eq. (36): ``U = -K_p e - K_d e' - K_i int e``; its ``s`` output is ``int e``.
* Classical SMC: ``s = e' + lambda e``, ``U = -lambda e' - rho sat(s / Phi)``
  (equivalent control of ``s' = U + lambda e'`` plus the same switching term).
  It has a reaching phase from ``s(0) = e'(0) + lambda e(0)``.
* Feedback linearisation, eq. (35), with the **nominal** parameters:
  ``U_C = B_w^+ (P_des'' - A_w P_w' - U)``, built by :class:`omni_toolbox.plant.Dynamics`
  (``B_w^+ = B_w^{-1}`` for three wheels; only ``cos(theta)`` and ``sin(theta)``
  are evaluated, once).
* Saturation: every wheel voltage is clipped to ``[-V_max, V_max]`` (the drive
  limits each wheel independently).
* Anti-windup (back-calculation; tested in ``test_laws.py``). The acceleration the
  saturated voltages actually produce on the nominal model is
  ``U_ach = U - B_w (U_C,sat - U_C)``. The integral is updated at ``T_s`` by
  forward Euler, ``int e_{k+1} = int e_k + T_s (e_k + (U_k - U_ach,k) / K_aw)``:

  - ISMC: ``K_aw = K_p``. Then ``s' = U_1 + d`` holds even while saturated,
    i.e. the surface integrates the control actually applied (eq. (21) with the
    achieved ``u_0``): in the nominal case ``s`` stays 0 and nothing winds up.
  - PID: ``K_aw = K_i T_t`` with the tracking time ``T_t = sqrt(K_d / K_i)``
    (``sqrt(T_i T_d)``, Astrom and Hagglund).

  Without saturation ``U_ach = U`` and the update is the plain integral.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from omni_toolbox.conventions import wrap_angle
from omni_toolbox.laws.parameters import LawKind, state_size
from omni_toolbox.plant import Dynamics
from omni_toolbox.signals import LAW_PARAMETER_LAYOUT, REFERENCE_LAYOUT, controller_state_layout

if TYPE_CHECKING:
    import casadi

__all__ = ["heading_error", "initial_expressions", "law_expressions"]


def _sat(value: casadi.SX) -> casadi.SX:
    import casadi as ca

    return ca.fmin(ca.fmax(value, -1.0), 1.0)


def _switching(s: casadi.SX, rho: casadi.SX, phi: casadi.SX) -> casadi.SX:
    """``rho sat(s / Phi)`` of eq. (52); ``sgn(s)`` (eq. (50)) when ``Phi = 0``."""
    import casadi as ca

    return rho * _sat(s / ca.fmax(phi, np.finfo(float).tiny))


def heading_error(reference: casadi.SX, pose: casadi.SX) -> casadi.SX:
    """``e = P_des - P_w`` (eq. (30)) with ``e_theta`` wrapped to ``(-pi, pi]``.

    The wrap (:func:`omni_toolbox.conventions.wrap_angle`) makes a heading that
    crosses ``+-pi`` read as the small error it is, not as ``+-2 pi``.
    """
    import casadi as ca

    e = reference - pose
    return ca.vertcat(e[0], e[1], wrap_angle(e[2], ceil=ca.ceil))


def law_expressions(
    kind: LawKind,
    wheel_angles: Sequence[float],
    x: casadi.SX,
    pose: casadi.SX,
    velocity: casadi.SX,
    ref: casadi.SX,
    p: casadi.SX,
    *,
    anti_windup: bool = True,
) -> list[casadi.SX]:
    """``[voltage, s, x_next, e, e_dot, U]`` of law ``kind`` (module docstring), merged by CSE."""
    import casadi as ca

    g = LAW_PARAMETER_LAYOUT.split(p)
    r = REFERENCE_LAYOUT.split(ref)
    state = controller_state_layout(kind).split(x)
    e = heading_error(r["position"], pose)  # eq. (30), e_theta wrapped
    e_dot = r["velocity"] - velocity
    if kind == "ismc":
        s = e_dot + g["kd"] * e + g["kp"] * state["int_e"] - state["s0"]  # eq. (49)
        u = -g["kp"] * e - g["kd"] * e_dot - _switching(s, g["rho"], g["phi"])  # eq. (52)
        k_aw = g["kp"]
    elif kind == "pid":
        s = state["int_e"]
        u = -g["kp_pid"] * e - g["kd_pid"] * e_dot - g["ki_pid"] * state["int_e"]  # eq. (36)
        k_aw = g["ki_pid"] * ca.sqrt(g["kd_pid"] / g["ki_pid"])
    else:
        s = e_dot + g["lambda"] * e
        u = -g["lambda"] * e_dot - _switching(s, g["rho"], g["phi"])
        k_aw = g["lambda"]  # unused: classical SMC has no integral state
    model = Dynamics(wheel_angles, pose[2], g)
    command = model.allocate(r["acceleration"] - model.damping(velocity) - u)  # eq. (35)
    limit = g["voltage_limit"]
    voltage = ca.fmin(ca.fmax(command, -limit), limit)
    if kind == "smc":
        x_next = x
    else:
        integrand = e
        if anti_windup:
            # U - U_ach = B_w (U_C,sat - U_C): the acceleration the clipping removed.
            integrand = e + model.forward(voltage - command) / k_aw
        # The integral advances; the stored initial terms (ISMC) stay.
        stored = [state["s0"]] if "s0" in state else []
        x_next = ca.vertcat(state["int_e"] + g["sample_time"] * integrand, *stored)
    # One evaluation of each common subexpression (e.g. the clipped voltages).
    return list(ca.cse([voltage, s, x_next, e, e_dot, u]))


def initial_expressions(
    kind: LawKind, pose: casadi.SX, velocity: casadi.SX, ref: casadi.SX, p: casadi.SX
) -> casadi.SX:
    """The controller state at reset; for ISMC eq. (22): ``s(0) = 0``."""
    import casadi as ca

    g = LAW_PARAMETER_LAYOUT.split(p)
    r = REFERENCE_LAYOUT.split(ref)
    if kind == "ismc":
        # s(0) = 0 needs s0 = K_d e(0) + e'(0), with int e(0) = 0.
        s0 = g["kd"] * heading_error(r["position"], pose) + r["velocity"] - velocity
        return ca.vertcat(ca.SX.zeros(3), s0)
    return ca.SX.zeros(state_size(kind))
