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
* Super-twisting (Levant 1993) on the ISMC's ``s`` of eq. (49):
  ``U = U_0 - k_1 |s|^(1/2) sgn(s) + v`` with ``v_{k+1} = v_k - T_s k_2 sgn(s_k)``;
  ``v`` holds while the clipping cuts that axis (with anti-windup).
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
  - STA: ``K_aw = K_p``, as ISMC (the same ``s``).
  - PID: ``K_aw = K_i T_t`` with the tracking time ``T_t = sqrt(K_d / K_i)``
    (``sqrt(T_i T_d)``, Astrom and Hagglund).

  Without saturation ``U_ach = U`` and the update is the plain integral.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from omni_toolbox.controllers import ISMC, PID, SMC, STA, controller
from omni_toolbox.conventions import wrap_angle
from omni_toolbox.laws.parameters import LawKind, levant_gains
from omni_toolbox.plant import Dynamics
from omni_toolbox.signals import LAW_PARAMETER_LAYOUT, REFERENCE_LAYOUT, controller_state_layout

if TYPE_CHECKING:
    import casadi

__all__ = ["BUILDERS", "LawTerms", "heading_error", "initial_expressions", "law_expressions"]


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


@dataclass(frozen=True)
class LawTerms:
    """What a controller's builder defines: its ``s``, its ``U`` and how its state advances.

    Attributes
    ----------
    s : SX (3)
        The ``s`` output (registry: ``s_meaning``).
    u : SX (3)
        The commanded outer-loop acceleration ``U`` of eq. (33).
    k_aw : SX (3) or None
        The back-calculation gain of the integral ``int e``; None without one.
    advance : callable or None
        ``clipped -> {field: next value}`` for the state fields other than ``int_e``
        that change (``s0`` never does); ``clipped = U - U_ach`` is the acceleration
        the voltage clipping removed (0 without anti-windup).
    """

    s: casadi.SX
    u: casadi.SX
    k_aw: casadi.SX | None
    advance: Callable[[casadi.SX], dict[str, casadi.SX]] | None = None


Signals = dict[str, "casadi.SX"]
"""Named parts of a split SX vector (gains, state fields)."""
Builder = Callable[[Signals, Signals, "casadi.SX", "casadi.SX"], LawTerms]


def _integral_surface(g: Signals, state: Signals, e: casadi.SX, e_dot: casadi.SX) -> casadi.SX:
    """``s = e' + K_d e + K_p int e - s0``, eq. (49)."""
    return e_dot + g["kd"] * e + g["kp"] * state["int_e"] - state["s0"]


def _ismc(g: Signals, state: Signals, e: casadi.SX, e_dot: casadi.SX) -> LawTerms:
    """ISMC, eqs. (49), (52): ``U = -K_p e - K_d e' - rho sat(s / Phi)``."""
    s = _integral_surface(g, state, e, e_dot)
    u = -g["kp"] * e - g["kd"] * e_dot - _switching(s, g["rho"], g["phi"])
    return LawTerms(s, u, k_aw=g["kp"])


def _pid(g: Signals, state: Signals, e: casadi.SX, e_dot: casadi.SX) -> LawTerms:
    """PID, eq. (36): ``U = -K_p e - K_d e' - K_i int e``; ``s`` is ``int e``."""
    import casadi as ca

    u = -g["kp_pid"] * e - g["kd_pid"] * e_dot - g["ki_pid"] * state["int_e"]
    return LawTerms(state["int_e"], u, k_aw=g["ki_pid"] * ca.sqrt(g["kd_pid"] / g["ki_pid"]))


def _smc(g: Signals, state: Signals, e: casadi.SX, e_dot: casadi.SX) -> LawTerms:
    """Classical SMC: ``s = e' + lambda e``, ``U = -lambda e' - rho sat(s / Phi)``."""
    s = e_dot + g["lambda"] * e
    return LawTerms(s, -g["lambda"] * e_dot - _switching(s, g["rho"], g["phi"]), k_aw=None)


def _sta(g: Signals, state: Signals, e: casadi.SX, e_dot: casadi.SX) -> LawTerms:
    """Super-twisting (Levant 1993) on eq. (49)'s ``s``.

    ``U = -K_p e - K_d e' - k_1 |s|^(1/2) sgn(s) + v`` and ``v' = -k_2 sgn(s)``, by
    forward Euler at ``T_s``, with ``k_1, k_2`` from ``rho`` and ``K_p`` by Levant's rule
    (:func:`~omni_toolbox.laws.parameters.levant_gains`). With anti-windup ``v`` holds
    on an axis whose acceleration the clipping cut (conditional integration): the
    ``int e`` update already keeps ``s`` honest, and an integrating ``v`` would wind up.
    """
    import casadi as ca

    s = _integral_surface(g, state, e, e_dot)
    sign = ca.sign(s)
    k1, k2 = levant_gains(g["rho"], g["kp"])
    u = -g["kp"] * e - g["kd"] * e_dot - k1 * ca.sqrt(ca.fabs(s)) * sign + state["v"]

    def advance(clipped: casadi.SX) -> dict[str, casadi.SX]:
        stepped = state["v"] - g["sample_time"] * k2 * sign
        return {"v": ca.if_else(clipped == 0, stepped, state["v"])}

    return LawTerms(s, u, k_aw=g["kp"], advance=advance)


BUILDERS: dict[str, Builder] = {
    ISMC.name: _ismc,
    PID.name: _pid,
    SMC.name: _smc,
    STA.name: _sta,
}
"""One builder per controller of the registry (``tests/omni_toolbox/test_controllers.py``)."""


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
    terms = BUILDERS[kind](g, state, e, e_dot)
    model = Dynamics(wheel_angles, pose[2], g)
    command = model.allocate(r["acceleration"] - model.damping(velocity) - terms.u)  # eq. (35)
    limit = g["voltage_limit"]
    voltage = ca.fmin(ca.fmax(command, -limit), limit)
    # U - U_ach = B_w (U_C,sat - U_C): the acceleration the clipping removed.
    clipped = model.forward(voltage - command) if anti_windup else None
    x_next = _next_state(kind, state, terms, e, clipped, g["sample_time"]) if state else x
    # One evaluation of each common subexpression (e.g. the clipped voltages).
    return list(ca.cse([voltage, terms.s, x_next, e, e_dot, terms.u]))


def _next_state(
    kind: LawKind,
    state: Signals,
    terms: LawTerms,
    e: casadi.SX,
    clipped: casadi.SX | None,
    sample_time: casadi.SX,
) -> casadi.SX:
    """The state at the next sample, field by field in the registry's order.

    ``int e`` advances by forward Euler, with back-calculation when ``clipped`` is
    given (``int e + T_s (e + clipped / K_aw)``); the builder's ``advance`` moves its
    own fields, and the stored initial terms (``s0``) stay.
    """
    import casadi as ca

    moved = {}
    if terms.advance is not None:
        moved = terms.advance(ca.SX.zeros(3) if clipped is None else clipped)
    if "int_e" in state and terms.k_aw is not None:
        integrand = e if clipped is None else e + clipped / terms.k_aw
        moved["int_e"] = state["int_e"] + sample_time * integrand
    return ca.vertcat(*(moved.get(name, state[name]) for name, _ in controller(kind).state))


def initial_expressions(
    kind: LawKind, pose: casadi.SX, velocity: casadi.SX, ref: casadi.SX, p: casadi.SX
) -> casadi.SX:
    """The controller state at reset: 0, except ``s0`` where the law stores it.

    ``s(0) = 0`` of eq. (22) needs ``s0 = K_d e(0) + e'(0)`` with ``int e(0) = 0``.
    """
    import casadi as ca

    g = LAW_PARAMETER_LAYOUT.split(p)
    r = REFERENCE_LAYOUT.split(ref)
    fields = controller(kind).state
    if not fields:
        return ca.SX.zeros(0)
    s0 = g["kd"] * heading_error(r["position"], pose) + r["velocity"] - velocity
    return ca.vertcat(
        *(s0 if name == "s0" else ca.SX.zeros(len(elements)) for name, elements in fields)
    )
