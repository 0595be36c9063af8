"""The parametric law in coefficient form: what the fixed-point step multiplies by.

The same law as :func:`omni_toolbox.laws.parametric_law_function` (eqs. (35), (36),
(47)-(52) and the anti-windup of :mod:`omni_toolbox.laws.expressions`), written for a
symmetric wheel layout (``A_w = diag(a_1, a_1, a_2)``, eq. (9)) so that every product of
parameters alone is one element of ``q = setup(p)``, computed once when the parameters
are set, and the step multiplies each signal once (on a Cortex-M0 a 32 x 32-bit product
costs some 30 instructions; the general law with its divisions hoisted,
:func:`~.parameters.hoisted_functions`, left chains such as ``(0.75 g_d / M) v`` and
``(1 / g_f)(M ...)`` in the step).

Per axis ``i`` (x, y, theta), with ``U`` of eq. (52) (ISMC) or (36) (PID), eq. (35) is::

    W_i = sigma_i (P_des''_i + delta_i P_w'_i + K_p e_i + K_d e'_i + rho sat(s_i / Phi_i))
                                                      [PID: ... + K_i int e_i]
    U_C = B_c^T [R(theta)^T [W_x, W_y], W_theta]

since ``B_w^+ = (1/g_f) C D^{-1} R^T diag(M, M, I)`` with ``C = B_c^T G^-1``, ``G =
diag(G_xx, G_xx, G_zz)``:

* ``sigma = (M/(g_f G_xx), M/(g_f G_xx), I/(L g_f G_zz))``, so that the wheel matrix is
  ``B_c^T`` itself (rows ``(cos d_i, sin d_i, 1)``: one product for each pair ``+-sin d``,
  the rest shifts and sums);
* ``delta = -a = (g_d G_xx/M, g_d G_xx/M, g_d G_zz L^2/I)``.

(``B_c`` and ``G`` are those of :class:`omni_toolbox.plant.Geometry`.) The anti-windup
integrand ``e + B_w (U_C,sat - U_C) / K_aw`` is ``e_i + beta_i [R(theta) [F_x, F_y],
F_theta]_i``, with ``F = B_c (U_C,sat - U_C)`` and ``beta = (g_f/(M K_aw), g_f/(M K_aw),
g_f L/(I K_aw))``, where ``K_aw = K_p`` (ISMC) or ``K_i sqrt(K_d/K_i) = sqrt(K_i K_d)``
(PID). ``s = e' + K_d e + K_p int e - s0`` (eq. (49)) and the gains in the bracket are
read from ``p``; ``q`` also holds ``1/Phi``. Constant rows are summed with one product per
distinct factor (``0.866 (r_2 - r_3)``, not two).

An asymmetric layout (``A_w`` not diagonal) has no such form: :func:`coefficient_functions`
returns None and the caller keeps the general law with its divisions hoisted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from omni_toolbox import controllers
from omni_toolbox.laws import LawKind
from omni_toolbox.laws.expressions import heading_error
from omni_toolbox.laws.functions import parametric_initial_state_function
from omni_toolbox.laws.parameters import state_size
from omni_toolbox.plant import Geometry, geometry
from omni_toolbox.signals import LAW_PARAMETER_LAYOUT, REFERENCE_LAYOUT, controller_state_layout

if TYPE_CHECKING:
    import casadi

__all__ = ["coefficient_functions"]


class _Coefficients:
    """The expressions of ``q`` in ``p``; equal expressions share one element."""

    def __init__(self) -> None:
        import casadi as ca

        self._ca = ca
        self.expressions: list[casadi.SX] = []
        self.symbols: list[casadi.SX] = []

    def __call__(self, expression: casadi.SX) -> casadi.SX:
        """The element of ``q`` that holds ``expression``."""
        for known, symbol in zip(self.expressions, self.symbols, strict=True):
            if self._ca.is_equal(known, expression, 8):
                return symbol
        self.expressions.append(expression)
        self.symbols.append(self._ca.SX.sym(f"q_{len(self.symbols)}"))
        return self.symbols[-1]


def _combination(terms: Sequence[tuple[float, casadi.SX]]) -> casadi.SX:
    """``sum(k_j v_j)`` with one product per group of factors equal up to sign and a power
    of two (``(1/3)(2 a + b)``, ``0.866 (a - b)``): the rest are shifts and sums.

    Each group is written ``+-c S`` with a positive term first in ``S``, and positive
    groups first: rows that share a group share its product (CSE), and no row is a
    negation (the lowering finds the clamp residual ``U_C,sat - U_C`` as a difference)."""
    groups: list[tuple[float, list[tuple[float, casadi.SX]]]] = []
    for k, value in terms:
        if abs(k) <= 1e-15:
            continue  # an exact zero of the matrix (e.g. sin 0)
        for base, members in groups:
            ratio = abs(k) / base
            power = round(math.log2(ratio))
            if abs(power) <= 4 and abs(ratio / 2.0**power - 1.0) <= 1e-12:
                members.append((math.copysign(2.0**power, k), value))
                break
        else:
            groups.append((abs(k), [(math.copysign(1.0, k), value)]))
    signed = []
    for base, members in groups:
        sign = 1.0 if any(w > 0 for w, _ in members) else -1.0
        inner = _signed_sum([(w * sign, value) for w, value in members])
        signed.append((sign, inner if base == 1.0 else base * inner))
    return _signed_sum(signed)


def _signed_sum(terms: Sequence[tuple[float, casadi.SX]]) -> casadi.SX:
    """``sum(k_j v_j)``, positive ``k`` first, ``+-1`` as a sum or a difference."""
    ordered = sorted(terms, key=lambda term: term[0] < 0)
    total = None
    for k, value in ordered:
        term = value if abs(k) == 1.0 else abs(k) * value
        if total is None:
            total = term if k > 0 else -term
        else:
            total = total + term if k > 0 else total - term
    if total is None:
        raise ValueError("an empty combination")
    return total


def _wheel_commands(geo: Geometry, body: tuple[casadi.SX, ...]) -> casadi.SX:
    """``U_C = B_c^T body``: wheel ``i`` gets ``cos d_i b_x + sin d_i b_y + b_theta``."""
    import casadi as ca

    rows = zip(geo.cosines, geo.sines, strict=True)
    return ca.vertcat(
        *(_combination([(cd, body[0]), (sd, body[1]), (1.0, body[2])]) for cd, sd in rows)
    )


def _wheel_forces(geo: Geometry, residual: list[casadi.SX]) -> tuple[casadi.SX, ...]:
    """``F = B_c r``: the body force and moment (over ``g_f``, ``L``) of wheel values ``r``."""
    return (
        _combination(list(zip(geo.cosines, residual, strict=True))),
        _combination(list(zip(geo.sines, residual, strict=True))),
        _combination([(1.0, r_j) for r_j in residual]),
    )


def _sat(value: casadi.SX) -> casadi.SX:
    import casadi as ca

    return ca.fmin(ca.fmax(value, -1.0), 1.0)


def coefficient_functions(
    kind: LawKind, wheel_angles: Sequence[float]
) -> tuple[casadi.Function, casadi.Function, casadi.Function] | None:
    """``(law, setup, init)`` of law ``kind`` in coefficient form (module docstring).

    ``law(x, pose, velocity, ref, p, q) -> (voltage, s, x_next)`` reads from ``p`` the
    gains inside the bracket (``K_p``, ``K_d`` and ``rho``, or ``K_i``; those of ``s``),
    the voltage limit and ``T_s``, and the rest from ``q``;
    ``setup(p) -> q``; ``init`` is :func:`~omni_toolbox.laws.parametric_initial_state_function`.
    None for an asymmetric layout or a law other than ISMC and PID.
    """
    import casadi as ca

    geo = geometry(wheel_angles)
    if not geo.symmetric or not controllers.controller(kind).fixed_point:
        return None
    x = ca.SX.sym("x", state_size(kind))
    pose, velocity = ca.SX.sym("pose", 3), ca.SX.sym("velocity", 3)
    ref, p = ca.SX.sym("ref", REFERENCE_LAYOUT.size), ca.SX.sym("p", LAW_PARAMETER_LAYOUT.size)
    g = LAW_PARAMETER_LAYOUT.split(p)
    r = REFERENCE_LAYOUT.split(ref)
    state = controller_state_layout(kind).split(x)
    q = _Coefficients()
    mass, inertia, arm = g["mass"], g["inertia"], g["body_radius"]
    force, damping = g["force_gain"], g["damping_gain"]
    gram_xx, gram_zz = float(geo.gram[0, 0]), float(geo.gram[2, 2])
    # sigma holds G^-1 = diag(1/G_xx, 1/G_xx, 1/G_zz): the allocation C = B_c^T G^-1 is
    # then the wheel matrix B_c^T itself (module docstring).
    sigma = (
        mass / (force * gram_xx),
        mass / (force * gram_xx),
        inertia / (arm * force * gram_zz),
    )
    delta = (damping * gram_xx / mass,) * 2 + (damping * gram_zz * arm**2 / inertia,)
    sliding = kind == controllers.ISMC.name  # the fixed-point laws: ISMC and PID
    if sliding:
        k_p, k_d, k_aw = g["kp"], g["kd"], g["kp"]
    else:
        # K_i sqrt(K_d / K_i) of the general law, with one root and no division.
        k_p, k_d, k_aw = g["kp_pid"], g["kd_pid"], ca.sqrt(g["ki_pid"] * g["kd_pid"])
    e = heading_error(r["position"], pose)  # eq. (30), e_theta wrapped
    e_dot = r["velocity"] - velocity
    w, s = [], []
    for i in range(3):
        if sliding:
            s_i = e_dot[i] + k_d[i] * e[i] + k_p[i] * state["int_e"][i] - state["s0"][i]  # (49)
            inverse = q(1.0 / ca.fmax(g["phi"][i], np.finfo(float).tiny))
            last = g["rho"][i] * _sat(s_i * inverse)  # eq. (52)
        else:
            s_i = state["int_e"][i]
            last = g["ki_pid"][i] * state["int_e"][i]  # eq. (36)
        s.append(s_i)
        minus_u = k_p[i] * e[i] + k_d[i] * e_dot[i] + last
        w.append(q(sigma[i]) * (r["acceleration"][i] + q(delta[i]) * velocity[i] + minus_u))
    c, sn = ca.cos(pose[2]), ca.sin(pose[2])
    command = _wheel_commands(geo, (c * w[0] + sn * w[1], -sn * w[0] + c * w[1], w[2]))
    limit = g["voltage_limit"]
    voltage = ca.fmin(ca.fmax(command, -limit), limit)
    # B_w (U_C,sat - U_C) / K_aw per axis: beta times the residual's world force.
    f_x, f_y, f_t = _wheel_forces(geo, [voltage[j] - command[j] for j in range(geo.n_wheels)])
    world = (c * f_x - sn * f_y, sn * f_x + c * f_y, f_t)
    beta = (force / (mass * k_aw[0]), force / (mass * k_aw[1]), force * arm / (inertia * k_aw[2]))
    integrand = [e[i] + q(beta[i]) * world[i] for i in range(3)]
    stored = [state["s0"]] if "s0" in state else []
    x_next = ca.vertcat(
        *(state["int_e"][i] + g["sample_time"] * integrand[i] for i in range(3)), *stored
    )
    outputs = list(ca.cse([voltage, ca.vertcat(*s), x_next]))
    q_vector = ca.SX.sym("q", len(q.symbols))
    outputs = ca.substitute(outputs, [ca.vertcat(*q.symbols)], [q_vector])
    law = ca.Function(
        f"{kind}_law",
        [x, pose, velocity, ref, p, q_vector],
        outputs,
        ["x", "pose", "velocity", "ref", "p", "q"],
        ["voltage", "s", "x_next"],
    )
    setup = ca.Function(f"{kind}_setup", [p], [ca.cse(ca.vertcat(*q.expressions))], ["p"], ["q"])
    return law, setup, parametric_initial_state_function(kind)
