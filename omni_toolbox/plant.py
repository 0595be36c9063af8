"""The robot's dynamics, eq. (9), as CasADi SX expressions: the one runtime definition.

Everything at run time that needs eq. (9) builds it here: the nominal model
inside the control laws (eq. (35) and the anti-windup, :mod:`omni_toolbox.laws`),
the model-based velocity observer (:mod:`omni_toolbox.sensing`), the true plant
of the closed-loop simulator (:mod:`omni_toolbox.simulate`) and the example
plant and verification of the C export (``omni_toolbox.codegen``), through
:func:`derivative_function` and :func:`step_function`. The NumPy
:mod:`omni_toolbox.model` is the independent oracle these are tested against.

Eq. (9) with the world load and the wheel traction of
:mod:`omni_toolbox.disturbances`:

.. math::

    P_w'' = A_w P_w' + B_w(\\theta) U_C + H R(\\theta) B_k f_{fric}(v) + H [F_x, F_y, M]^T,

    A_w P_w' = -g_d H R B_k B_k^T R^T P_w', \\qquad B_w = g_f H R B_k,

with ``g_f = force_gain``, ``g_d = damping_gain`` (:class:`~omni_toolbox.params.RobotParams`),
``H = diag(1/M_t, 1/M_t, 1/I_z)`` (eq. (1)), ``B_k = D B_c``, ``D = diag(1, 1, L)``,
``B_c`` the columns ``[cos d_i, sin d_i, 1]`` (eq. (3)) and the rim speeds
``v = (R B_k)^T P_w'`` (eq. (5)). For a symmetric layout
(:func:`omni_toolbox.model.has_symmetric_layout`) ``B_c B_c^T = diag(3/2, 3/2, 3)``
and ``A_w = diag(a_1, a_1, a_2)`` is evaluated as that constant diagonal.

Plant state and parameter orders (``omni_toolbox.signals``)
-----------------------------------------------------------
* ``state = [x, y, theta, x', y', theta', phi_1 .. phi_n]`` (m, rad, m/s, rad/s;
  ``phi`` the wheel angles in rad, read by the encoders), :func:`signals.plant_state_layout`;
* ``voltage = [u_1 .. u_n]`` (V), clipped at the plant's own ``voltage_limit``;
* ``p_plant``: :data:`PLANT_PARAMETERS`
  ``(mass, inertia, body_radius, wheel_radius, force_gain, damping_gain, voltage_limit)``;
* ``p_dist``: ``disturbances.DISTURBANCE_PARAMETERS`` (zeros and ``step_t = 1e300``,
  ``friction_speed = 1``: no disturbance; build with ``disturbance_parameters(())``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Final

import numpy as np
import numpy.typing as npt

from omni_toolbox.disturbances import friction_expression, world_load_expression
from omni_toolbox.integrate import rk4_step
from omni_toolbox.model import has_symmetric_layout
from omni_toolbox.params import RobotArrays, RobotParams
from omni_toolbox.signals import (
    DISTURBANCE_PARAMETER_LAYOUT,
    PLANT_PARAMETER_LAYOUT,
    plant_state_layout,
)

if TYPE_CHECKING:
    import casadi

__all__ = [
    "PLANT_PARAMETERS",
    "Dynamics",
    "Geometry",
    "derivative_expression",
    "derivative_function",
    "geometry",
    "plant_parameters",
    "step_function",
]

Array = npt.NDArray[np.float64]

PLANT_PARAMETERS: Final = PLANT_PARAMETER_LAYOUT.elements
"""Order of the true-plant parameter vector ``p_plant``."""


def plant_parameters(robot: RobotParams | RobotArrays) -> Array:
    """True-plant vector(s) in the order :data:`PLANT_PARAMETERS`: ``(7,)`` or ``(B, 7)``."""
    return PLANT_PARAMETER_LAYOUT.pack({name: getattr(robot, name) for name in PLANT_PARAMETERS})


@dataclass(frozen=True, slots=True)
class Geometry:
    """The constant matrices of a wheel layout (angles ``d_i`` in rad, eq. (3)).

    Attributes
    ----------
    wheel_angles : tuple of float
    cosines, sines : tuple of float
        ``cos d_i``, ``sin d_i``.
    gram : ndarray, shape (3, 3)
        ``G_c = B_c B_c^T``.
    allocation : ndarray, shape (n, 3)
        ``C = B_c^T G_c^{-1}``, the minimum-norm right inverse of ``B_c``.
    symmetric : bool
        :func:`omni_toolbox.model.has_symmetric_layout`: ``A_w`` is a constant diagonal.
    """

    wheel_angles: tuple[float, ...]
    cosines: tuple[float, ...]
    sines: tuple[float, ...]
    gram: Array
    allocation: Array
    symmetric: bool

    @property
    def n_wheels(self) -> int:
        """Number of wheels."""
        return len(self.wheel_angles)


@lru_cache(maxsize=64)
def _geometry(wheel_angles: tuple[float, ...]) -> Geometry:
    angles = np.asarray(wheel_angles, dtype=float)
    b_c = np.vstack([np.cos(angles), np.sin(angles), np.ones_like(angles)])
    gram = b_c @ b_c.T
    allocation = np.linalg.solve(gram, b_c).T
    for shared in (gram, allocation):  # cached and shared: read-only
        shared.setflags(write=False)
    return Geometry(
        wheel_angles=wheel_angles,
        cosines=tuple(float(v) for v in b_c[0]),
        sines=tuple(float(v) for v in b_c[1]),
        gram=gram,
        allocation=allocation,
        symmetric=has_symmetric_layout(wheel_angles),
    )


def geometry(wheel_angles: Sequence[float]) -> Geometry:
    """The :class:`Geometry` of ``wheel_angles`` (rad), cached per layout."""
    return _geometry(tuple(float(a) for a in wheel_angles))


def _sum(terms: list[Any]) -> Any:
    import casadi as ca

    return sum(terms[1:], terms[0]) if terms else ca.SX(0)


class Dynamics:
    """Eq. (9) at one heading ``theta``, sharing one ``cos`` and ``sin`` of it.

    Parameters
    ----------
    wheel_angles : sequence of float
        The layout, rad (structural: baked into the expressions).
    theta : casadi.SX
        Heading, rad.
    model : mapping
        SX scalars (or numbers) ``mass`` (kg), ``inertia`` (kg m^2), ``body_radius``
        (m), ``force_gain`` (N/V) and ``damping_gain`` (N s/m); other keys are ignored.
    """

    def __init__(self, wheel_angles: Sequence[float], theta: Any, model: Mapping[str, Any]):
        import casadi as ca

        self._ca = ca
        self.geometry = geometry(wheel_angles)
        self.c, self.s = ca.cos(theta), ca.sin(theta)
        self._m = model
        # Reciprocals, evaluated once and shared by every use (and every RK4 stage).
        self._per_mass = 1.0 / model["mass"]
        self._per_inertia = 1.0 / model["inertia"]

    def _world(self, body_x: Any, body_y: Any, moment: Any) -> Any:
        """``H R(theta) [f_x, f_y, M]``: body force and torque to world acceleration (eq. (4))."""
        c, s = self.c, self.s
        return self._ca.vertcat(
            (c * body_x - s * body_y) * self._per_mass,
            (s * body_x + c * body_y) * self._per_mass,
            moment * self._per_inertia,
        )

    def rim_speeds(self, velocity: Any) -> Any:
        """``v = (R B_k)^T P_w'``, m/s: the rim speed of each wheel (eq. (5))."""
        c, s, geo = self.c, self.s, self.geometry
        body_x = c * velocity[0] + s * velocity[1]
        body_y = -s * velocity[0] + c * velocity[1]
        arm = self._m["body_radius"]
        return self._ca.vertcat(
            *(
                cd * body_x + sd * body_y + arm * velocity[2]
                for cd, sd in zip(geo.cosines, geo.sines, strict=True)
            )
        )

    def damping(self, velocity: Any) -> Any:
        """``A_w P_w'`` of eq. (9), m/s^2 and rad/s^2."""
        ca, m, geo = self._ca, self._m, self.geometry
        g_d, arm = m["damping_gain"], m["body_radius"]
        if geo.symmetric:
            # A_w = diag(a_1, a_1, a_2), a_1 = -g_d G_xx / M, a_2 = -g_d G_zz L^2 / I (eq. (9)).
            a_1 = -g_d * float(geo.gram[0, 0]) * self._per_mass
            a_2 = -g_d * float(geo.gram[2, 2]) * arm**2 * self._per_inertia
            return ca.vertcat(a_1 * velocity[0], a_1 * velocity[1], a_2 * velocity[2])
        # Any layout: -g_d H D R G_c R^T D P_w' (D = diag(1, 1, L) commutes with R).
        c, s = self.c, self.s
        w = ca.vertcat(velocity[0], velocity[1], arm * velocity[2])
        body = ca.vertcat(c * w[0] + s * w[1], -s * w[0] + c * w[1], w[2])
        body = ca.mtimes(ca.DM(geo.gram), body)
        return self._world(-g_d * body[0], -g_d * body[1], -g_d * arm * body[2])

    def forward(self, voltage: Any, *, traction: Any = None) -> Any:
        """``B_w U_C`` of eq. (9), plus ``H R B_k traction`` for per-wheel rim forces (N)."""
        geo, g_f = self.geometry, self._m["force_gain"]
        force = [g_f * voltage[i] for i in range(geo.n_wheels)]
        if traction is not None:
            force = [f + traction[i] for i, f in enumerate(force)]
        f_x = _sum([cd * f for cd, f in zip(geo.cosines, force, strict=True)])
        f_y = _sum([sd * f for sd, f in zip(geo.sines, force, strict=True)])
        return self._world(f_x, f_y, self._m["body_radius"] * _sum(force))

    def acceleration(
        self, velocity: Any, voltage: Any, *, traction: Any = None, load: Any = None
    ) -> Any:
        """``P_w''`` of eq. (9): ``A_w P_w' + B_w U_C``, plus traction and a world load.

        ``traction``: per-wheel rim forces (N); ``load``: ``[F_x, F_y, M]`` (N, N, N m).
        """
        result = self.damping(velocity) + self.forward(voltage, traction=traction)
        if load is not None:
            result = result + self._world_load(load)
        return result

    def _world_load(self, load: Any) -> Any:
        """``H [F_x, F_y, M]``: a world-frame load, no rotation (eq. (1))."""
        return self._ca.vertcat(
            load[0] * self._per_mass, load[1] * self._per_mass, load[2] * self._per_inertia
        )

    def allocate(self, acceleration: Any) -> Any:
        """``B_w^+ a``, V: the inverse of eq. (35) for any layout (``B_w^{-1}`` for 3 wheels).

        ``B_w^+ = B_w^T (B_w B_w^T)^{-1} = (1/g_f) C D^{-1} R^T diag(M_t, M_t, I_z)``.
        """
        m, c, s = self._m, self.c, self.s
        scale = 1.0 / m["force_gain"]
        w_x, w_y = m["mass"] * acceleration[0], m["mass"] * acceleration[1]
        body = [
            c * w_x + s * w_y,
            -s * w_x + c * w_y,
            m["inertia"] * acceleration[2] / m["body_radius"],
        ]
        rows = []
        for row in self.geometry.allocation:
            # Exact zeros of C (e.g. sin 0) are left out of the code.
            terms = [float(k) * b for k, b in zip(row, body, strict=True) if abs(k) > 1e-15]
            rows.append(scale * _sum(terms))
        return self._ca.vertcat(*rows)


def derivative_expression(
    wheel_angles: Sequence[float],
    state: casadi.SX,
    voltage: casadi.SX,
    t: casadi.SX,
    p_plant: casadi.SX,
    p_dist: casadi.SX,
    *,
    friction: bool = True,
    sine: bool = True,
) -> casadi.SX:
    """``d/dt [P_w, P_w', phi]`` of the true plant (module docstring), as SX.

    The voltage is clipped at ``voltage_limit`` (the drive's own limit). ``friction``
    and ``sine`` False leave those terms out of the code (their parameters are then
    ignored): ``tanh`` and ``sin`` are the costliest operations.
    """
    import casadi as ca

    layout = plant_state_layout(len(wheel_angles))
    x = layout.split(state)
    params = PLANT_PARAMETER_LAYOUT.split(p_plant)
    dynamics = Dynamics(wheel_angles, x["pose"][2], params)
    rim = dynamics.rim_speeds(x["velocity"])
    limit = params["voltage_limit"]
    applied = ca.fmin(ca.fmax(voltage, -limit), limit)
    traction = friction_expression(rim, p_dist) if friction else None
    load = world_load_expression(t, p_dist, sine=sine)
    accel = dynamics.acceleration(x["velocity"], applied, traction=traction, load=load)
    return ca.vertcat(x["velocity"], accel, rim * (1.0 / params["wheel_radius"]))


def _symbols(n_wheels: int) -> tuple[casadi.SX, ...]:
    import casadi as ca

    return (
        ca.SX.sym("state", plant_state_layout(n_wheels).size),
        ca.SX.sym("voltage", n_wheels),
        ca.SX.sym("t"),
        ca.SX.sym("p_plant", PLANT_PARAMETER_LAYOUT.size),
        ca.SX.sym("p_dist", DISTURBANCE_PARAMETER_LAYOUT.size),
    )


def derivative_function(
    wheel_angles: Sequence[float], *, friction: bool = True, sine: bool = True, name: str = "plant"
) -> casadi.Function:
    """The continuous plant: ``(state, voltage, t, p_plant, p_dist) -> state_dot``.

    Inputs (dense column vectors): ``state`` (6 + n), ``voltage`` (n, V), ``t`` (1, s),
    ``p_plant`` (7, :data:`PLANT_PARAMETERS`), ``p_dist`` (15,
    ``DISTURBANCE_PARAMETERS``); output ``state_dot`` (6 + n) in the order of
    ``state`` (module docstring). ``friction``/``sine`` as in :func:`derivative_expression`.
    """
    import casadi as ca

    state, voltage, t, p_plant, p_dist = _symbols(len(wheel_angles))
    derivative = derivative_expression(
        wheel_angles, state, voltage, t, p_plant, p_dist, friction=friction, sine=sine
    )
    return ca.Function(
        name,
        [state, voltage, t, p_plant, p_dist],
        [derivative],
        ["state", "voltage", "t", "p_plant", "p_dist"],
        ["state_dot"],
    )


def step_function(
    wheel_angles: Sequence[float],
    *,
    substeps: int = 1,
    friction: bool = True,
    sine: bool = True,
    name: str = "plant_step",
) -> casadi.Function:
    """One sample of the plant under a held voltage (ZOH): ``(state, voltage, t, h, p_plant,
    p_dist) -> state_next``.

    ``substeps`` classical RK4 steps (:func:`omni_toolbox.integrate.rk4_step`) of
    length ``h / substeps`` from time ``t`` (s) with ``voltage`` held over ``[t, t + h)``.
    Inputs and output as in :func:`derivative_function`, plus ``h`` (1, s). To bake a
    robot and no disturbance in (e.g. for C), call it on SX symbols with numeric
    ``p_plant = plant_parameters(robot)`` and ``p_dist = disturbance_parameters(())``.
    """
    import casadi as ca

    state, voltage, t, p_plant, p_dist = _symbols(len(wheel_angles))
    h = ca.SX.sym("h")

    def derivative(x: casadi.SX, time: casadi.SX) -> casadi.SX:
        return derivative_expression(
            wheel_angles, x, voltage, time, p_plant, p_dist, friction=friction, sine=sine
        )

    state_next = ca.cse(rk4_step(derivative, state, t, h, substeps=substeps))
    return ca.Function(
        name,
        [state, voltage, t, h, p_plant, p_dist],
        [state_next],
        ["state", "voltage", "t", "h", "p_plant", "p_dist"],
        ["state_next"],
    )
