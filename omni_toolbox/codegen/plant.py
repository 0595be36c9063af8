"""The plant the export is checked against: one sample of eq. (9), from the project's one model.

:func:`plant_step_function` is one classical RK4 step of length ``T_s`` of the
true plant of :mod:`omni_toolbox.simulate` (eq. (9) through the wheel forces,
eqs. (3)-(8); the voltage held over the sample and clipped at the drive's
limit), with the robot's parameters baked in and no loads or friction. It is
what ``example/main.c`` integrates (printed to C by CasADi) and what the
software-in-the-loop check of :mod:`omni_toolbox.codegen.sil` steps from
Python; neither writes the plant or the integrator itself.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from omni_toolbox.conventions import POSE, STATE, VELOCITY
from omni_toolbox.params import RobotParams

if TYPE_CHECKING:
    import casadi

__all__ = ["PLANT_STATE", "POSE_SLICE", "VELOCITY_SLICE", "plant_step_function"]

PLANT_STATE: Final = STATE
"""Order of the plant state ``x`` of :func:`plant_step_function`: ``[P_w, P_w']``."""
POSE_SLICE: Final = slice(0, len(POSE))
"""``P_w`` (m, m, rad) within :data:`PLANT_STATE`."""
VELOCITY_SLICE: Final = slice(len(POSE), len(POSE) + len(VELOCITY))
"""``P_w'`` (m/s, m/s, rad/s) within :data:`PLANT_STATE`."""


def plant_step_function(
    robot: RobotParams, sample_time: float, *, name: str = "plant_step"
) -> casadi.Function:
    """``(x, voltage) -> x_next``: one RK4 step of length ``sample_time`` of eq. (9).

    Parameters
    ----------
    robot : RobotParams
        The true robot (parameters baked in as constants).
    sample_time : float
        Step length, s (the controller's ``T_s``: the voltage is held over it).
    name : str
        Name of the CasADi function (and of the C function CasADi prints).

    Returns
    -------
    casadi.Function
        ``x`` (6) in the order :data:`PLANT_STATE`, ``voltage`` (n wheels, V)
        -> ``x_next`` (6). The wheel angles of the simulator's state do not
        feed back and are left out.
    """
    import casadi as ca

    from omni_toolbox.disturbances import disturbance_parameters
    from omni_toolbox.simulate import _rk4, plant_function, plant_parameters

    n = robot.n_wheels
    x, voltage = ca.SX.sym("x", len(PLANT_STATE)), ca.SX.sym("voltage", n)
    plant = plant_function(robot.wheel_angles)
    p_plant = ca.DM(plant_parameters(robot))
    p_dist = ca.DM(disturbance_parameters(()))

    def derivative(state: casadi.SX, time: casadi.SX) -> casadi.SX:
        return plant(state, voltage, time, p_plant, p_dist)

    full = _rk4(derivative, ca.vertcat(x, ca.SX.zeros(n)), 0.0, sample_time, 1)
    (x_next,) = ca.cse([full[0 : len(PLANT_STATE)]])
    return ca.Function(name, [x, voltage], [x_next], ["x", "voltage"], ["x_next"])
