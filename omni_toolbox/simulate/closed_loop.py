"""One sample of the sampled-data closed loop as a CasADi function, and its compiled form.

A sample ``k`` (:func:`closed_loop_function`) is: sensing of the true plant state
at ``t_k`` (:mod:`omni_toolbox.sensing`); the control law on the measurement
and ``P_des(t_k)`` (:mod:`omni_toolbox.laws`); the true plant of eq. (9)
(:mod:`omni_toolbox.plant`) with the voltage held over ``[t_k, t_k + T_s)``
(ZOH), integrated by ``substeps`` classical RK4 steps
(:func:`omni_toolbox.integrate.rk4_step`).

Vector layouts (:mod:`omni_toolbox.signals`): state
:func:`~omni_toolbox.signals.closed_loop_state_layout`, input
:data:`~omni_toolbox.signals.CLOSED_LOOP_INPUT_LAYOUT`, parameters
:data:`~omni_toolbox.signals.CLOSED_LOOP_PARAMETER_LAYOUT`, output
:func:`~omni_toolbox.signals.closed_loop_output_layout`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Final

from omni_toolbox import laws
from omni_toolbox.compiled import Stepper, compile_stepper
from omni_toolbox.integrate import rk4_step
from omni_toolbox.plant import derivative_expression
from omni_toolbox.sensing import IdealSensing, Sensing, measure_expression
from omni_toolbox.signals import (
    CLOSED_LOOP_INPUT_LAYOUT,
    CLOSED_LOOP_PARAMETER_LAYOUT,
    LAW_PARAMETER_LAYOUT,
    Layout,
    closed_loop_output_layout,
    closed_loop_state_layout,
    plant_state_layout,
    sensor_state_layout,
)

if TYPE_CHECKING:
    import casadi

__all__ = [
    "IDEAL",
    "Structure",
    "build_closed_loop",
    "closed_loop_function",
    "compiled_closed_loop",
]

IDEAL: Final = IdealSensing()
"""The default sensing: the controller sees the true state."""


@dataclass(frozen=True, slots=True)
class Structure:
    """What a compiled closed loop is specialised for (everything else is a parameter).

    ``friction``/``sine`` False compile without wheel friction / sinusoidal loads.
    """

    kind: laws.LawKind
    sensing: Sensing
    wheel_angles: tuple[float, ...]
    anti_windup: bool = True
    substeps: int = 1
    friction: bool = True
    sine: bool = True

    @property
    def n_wheels(self) -> int:
        """Number of wheels."""
        return len(self.wheel_angles)

    @property
    def state_layout(self) -> Layout:
        """Layout of the closed-loop state ``X``: ``plant``, ``controller``, ``sensor``."""
        return closed_loop_state_layout(self.kind, self.sensing.kind, self.n_wheels)

    @property
    def output_layout(self) -> Layout:
        """Layout of the logged output ``y`` (its width depends on the sensing kind)."""
        return closed_loop_output_layout(self.sensing.kind, self.n_wheels)


def closed_loop_function(
    kind: laws.LawKind,
    wheel_angles: Sequence[float],
    *,
    sensing: Sensing = IDEAL,
    anti_windup: bool = True,
    substeps: int = 1,
    friction: bool = True,
    sine: bool = True,
) -> casadi.Function:
    """One sample of the closed loop: ``step(X, u, p) -> (X_next, y)``.

    * ``X = [plant state (6 + n), controller state, sensor state]``;
    * ``u = [t, ref (9)]`` at the sample;
    * ``p = [law (laws.LAW_PARAMETERS), plant (PLANT_PARAMETERS),
      disturbance (DISTURBANCE_PARAMETERS), sensing (SENSING_PARAMETERS)]``;
    * ``y = [true pose (3), s (3), U (3), U_C (n)]``, then the measured pose (3) with
      encoder sensing.

    The nominal and the true robot share the wheel layout ``wheel_angles``.
    ``friction`` / ``sine`` False compile without wheel friction / sinusoidal loads.
    """
    angles = tuple(float(a) for a in wheel_angles)
    return build_closed_loop(
        Structure(kind, sensing, angles, anti_windup, substeps, friction, sine)
    )


def _build(structure: Structure) -> casadi.Function:
    """The CasADi function of :func:`closed_loop_function` (uncached)."""
    import casadi as ca

    angles = structure.wheel_angles
    state_layout, output_layout = structure.state_layout, structure.output_layout
    state = ca.SX.sym("X", state_layout.size)
    u = ca.SX.sym("u", CLOSED_LOOP_INPUT_LAYOUT.size)
    p = ca.SX.sym("p", CLOSED_LOOP_PARAMETER_LAYOUT.size)
    params = CLOSED_LOOP_PARAMETER_LAYOUT.split(p)
    x = state_layout.split(state)
    signal = CLOSED_LOOP_INPUT_LAYOUT.split(u)
    t, ref = signal["t"], signal["ref"]
    plant = x["plant"]
    true = plant_state_layout(structure.n_wheels).split(plant)
    p_law = params["law"]

    def nominal(theta: casadi.SX, velocity: casadi.SX, voltage: casadi.SX) -> casadi.SX:
        return laws.nominal_acceleration(angles, theta, velocity, voltage, p_law)

    pose_m, velocity_m, sensor_next = measure_expression(
        structure.sensing,
        angles,
        x["sensor"],
        true["pose"],
        true["velocity"],
        true["wheel_angle"],
        params["sensing"],
        nominal,
    )
    law = laws.parametric_law_function(structure.kind, angles, anti_windup=structure.anti_windup)
    voltage, s, ctrl_next, _, _, big_u = law(x["controller"], pose_m, velocity_m, ref, p_law)
    sensor_layout = sensor_state_layout(structure.sensing.kind, structure.n_wheels)
    if "last_voltage" in sensor_layout.names:
        # The observer's next prediction is driven by the voltage applied now.
        sensor_next = ca.vertcat(sensor_next[: sensor_layout.offset("last_voltage")], voltage)
    h = LAW_PARAMETER_LAYOUT.split(p_law)["sample_time"]

    def derivative(xp: casadi.SX, time: casadi.SX) -> casadi.SX:
        return derivative_expression(
            angles,
            xp,
            voltage,
            time,
            params["plant"],
            params["disturbance"],
            friction=structure.friction,
            sine=structure.sine,
        )

    plant_next = rk4_step(derivative, plant, t, h, substeps=structure.substeps)
    # The measured pose is logged only when it differs from the true one (encoders).
    signals = {
        "pose": true["pose"],
        "s": s,
        "U": big_u,
        "voltage": voltage,
        "measured_pose": pose_m,
    }
    output = ca.vertcat(*(signals[name] for name in output_layout.names))
    # Merge common subexpressions (the law's cos/sin of theta and RK4's first stage,
    # the clipped voltages, the reciprocals): about 10 % fewer operations.
    outputs = ca.cse([ca.vertcat(plant_next, ctrl_next, sensor_next), output])
    return ca.Function(
        f"omni_{structure.kind}_{structure.sensing.kind}_{structure.n_wheels}",
        [state, u, p],
        outputs,
        ["X", "u", "p"],
        ["X_next", "y"],
    )


build_closed_loop = lru_cache(maxsize=32)(_build)
"""Cached :func:`_build`: one CasADi function per :class:`Structure` (at most 32 kept)."""


@lru_cache(maxsize=32)
def compiled_closed_loop(structure: Structure) -> Stepper:
    """The closed loop of ``structure`` compiled to C with a batched time loop (cached)."""
    return compile_stepper(build_closed_loop(structure))
