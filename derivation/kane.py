"""The second, independent route to eqs. (1), (4), (5) and (9): Kane's method.

It uses ``sympy.physics.mechanics``.

Nothing here uses the matrices of :mod:`derivation.model`. The robot is one
rigid body moving in the plane; each wheel is a contact point on the body at
distance ``L`` from the centre, with a drive direction ``e_i``::

          e_i (drive direction, angle d_i in the body frame)
           ^
           |
    C -----P_i        P_i = C + L (sin d_i, -cos d_i)  so that  r_i x e_i = L z
   (centre)

The rim speed of wheel ``i`` is the velocity of ``P_i`` along ``e_i``. The
motor law is written from the armature circuit, ``u = R_a i + K_b omega_m``
with ``tau_m = K_t i``, the gearbox (``omega_m = n omega``, wheel torque
``n tau_m``) and the rim (``f = n tau_m / R_w``, ``omega = v_rim / R_w``); the
resulting traction force acts at ``P_i`` along ``e_i``. Kane's equations then
give the accelerations.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp
import sympy.physics.mechanics as me
from sympy import ImmutableMatrix as Matrix

from derivation.symbols import RobotSymbols
from omni_toolbox.exceptions import ShapeError

__all__ = ["KaneModel", "derive_kane"]


@dataclass(frozen=True, slots=True)
class KaneModel:
    """The equations of motion from Kane's method, in the symbols of :class:`RobotSymbols`.

    Attributes
    ----------
    mass_matrix : sympy.ImmutableMatrix
        Kane's mass matrix for the generalised speeds ``P_w'`` (eq. (1): ``H^{-1}``).
    force_acceleration : sympy.ImmutableMatrix
        ``P_w''`` when the wheel traction forces ``f_i`` are given (eq. (4)).
    rim_speeds : sympy.ImmutableMatrix
        Speed of each contact point along its drive direction, m/s (eq. (5): ``R_w omega``).
    acceleration : sympy.ImmutableMatrix
        ``P_w''`` as a function of ``P_w'`` and the voltages ``U_C`` (eq. (9)).
    """

    mass_matrix: Matrix
    force_acceleration: Matrix
    rim_speeds: Matrix
    acceleration: Matrix


def _traction_force(symbols: RobotSymbols, voltage: sp.Expr, rim_speed: sp.Expr) -> sp.Expr:
    """Traction force of one wheel from its armature circuit, gearbox and rim, N."""
    s = symbols
    wheel_speed = rim_speed / s.R_w
    motor_speed = s.n * wheel_speed
    current = (voltage - s.K_b * motor_speed) / s.R_a  # u = R_a i + K_b omega_m
    return s.n * s.K_t * current / s.R_w  # wheel torque n K_t i at radius R_w


def derive_kane(*, wheel_angles: Sequence[sp.Expr], symbols: RobotSymbols) -> KaneModel:
    """Equations of motion of the robot by Kane's method.

    Parameters
    ----------
    wheel_angles : sequence of sympy.Expr
        Exact drive-direction angles ``d_i``, rad (one per wheel).
    symbols : RobotSymbols
        The symbols to express the result in (those of :func:`derivation.derive`),
        so the two routes can be compared entry by entry.
    """
    s = symbols
    if len(wheel_angles) != len(s.voltages):
        raise ShapeError(
            f"wheel_angles has {len(wheel_angles)} angles but symbols are for "
            f"{len(s.voltages)} wheels"
        )
    coordinates = me.dynamicsymbols("q_x q_y q_theta")
    speeds = me.dynamicsymbols("v_x v_y v_theta")
    world = me.ReferenceFrame("N")
    body = world.orientnew("B", "Axis", (coordinates[2], world.z))
    body.set_ang_vel(world, speeds[2] * world.z)
    origin = me.Point("O")
    origin.set_vel(world, 0)
    centre = origin.locatenew("C", coordinates[0] * world.x + coordinates[1] * world.y)
    centre.set_vel(world, speeds[0] * world.x + speeds[1] * world.y)
    robot = me.RigidBody("robot", centre, body, s.M_t, (me.inertia(body, 0, 0, s.I_z), centre))

    loads = []
    rims = []
    for force, angle in zip(s.forces, wheel_angles, strict=True):
        drive = sp.cos(angle) * body.x + sp.sin(angle) * body.y
        contact = centre.locatenew("P", s.L * (sp.sin(angle) * body.x - sp.cos(angle) * body.y))
        contact.v2pt_theory(centre, world, body)
        rims.append(contact.vel(world).dot(drive))
        loads.append((contact, force * drive))

    kane = me.KanesMethod(
        world,
        q_ind=coordinates,
        u_ind=speeds,
        kd_eqs=[q.diff() - v for q, v in zip(coordinates, speeds, strict=True)],
    )
    kane.kanes_equations([robot], loads)
    mass_matrix = kane.mass_matrix
    forcing = kane.forcing

    # Back to plain symbols: q -> P_w, u -> P_w'.
    plain = dict(zip(coordinates, s.pose, strict=True)) | dict(zip(speeds, s.velocity, strict=True))
    mass_matrix = Matrix(me.msubs(mass_matrix, plain))
    forcing = Matrix(me.msubs(forcing, plain))
    rim_speeds = Matrix([sp.expand(me.msubs(rim, plain)) for rim in rims])
    force_acceleration = Matrix(mass_matrix.LUsolve(forcing).applyfunc(sp.expand))
    traction = {
        force: _traction_force(s, voltage, rim)
        for force, voltage, rim in zip(s.forces, s.voltages, rim_speeds, strict=True)
    }
    acceleration = Matrix(force_acceleration.xreplace(traction).applyfunc(sp.expand))
    return KaneModel(
        mass_matrix=mass_matrix,
        force_acceleration=force_acceleration,
        rim_speeds=rim_speeds,
        acceleration=acceleration,
    )
