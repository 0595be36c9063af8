"""The plant the export is checked against: one sample of eq. (9), from the project's one model.

:func:`plant_step_function` is one classical RK4 step of length ``T_s`` of the
true plant of :mod:`omni_toolbox.plant` (:func:`omni_toolbox.plant.step_function`:
eq. (9) through the wheel forces, eqs. (3)-(8); the voltage held over the
sample and clipped at the drive's limit), with the robot's parameters baked in
and no loads or friction. It is what ``example/main.c`` integrates (printed to
C by CasADi) and what the software-in-the-loop check of
:mod:`omni_toolbox.codegen.sil` steps from Python; neither writes the plant or
the integrator itself.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from omni_toolbox.conventions import POSE, VELOCITY
from omni_toolbox.params import RobotParams
from omni_toolbox.signals import Layout, plant_state_layout

if TYPE_CHECKING:
    import casadi

__all__ = ["PLANT_STATE", "plant_step_function"]

PLANT_STATE: Final = Layout.of("example plant state", ("pose", POSE), ("velocity", VELOCITY))
"""The state ``x`` of :func:`plant_step_function`: ``[P_w, P_w']`` (the simulator's plant
state without the wheel angles, which do not feed back)."""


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
        ``x`` in the layout :data:`PLANT_STATE`, ``voltage`` (n wheels, V)
        -> ``x_next`` (same layout).
    """
    import casadi as ca

    from omni_toolbox.disturbances import disturbance_parameters
    from omni_toolbox.plant import plant_parameters, step_function

    n = robot.n_wheels
    full = plant_state_layout(n)
    x, voltage = ca.SX.sym("x", PLANT_STATE.size), ca.SX.sym("voltage", n)
    state = ca.SX.zeros(full.size)
    for part in PLANT_STATE.names:
        state[full.slice(part)] = x[PLANT_STATE.slice(part)]
    step = step_function(robot.wheel_angles, friction=False, sine=False)
    p_plant, p_dist = ca.DM(plant_parameters(robot)), ca.DM(disturbance_parameters(()))
    state_next = step(state, voltage, 0.0, sample_time, p_plant, p_dist)
    x_next = ca.vertcat(*(state_next[full.slice(part)] for part in PLANT_STATE.names))
    return ca.Function(name, [x, voltage], [x_next], ["x", "voltage"], ["x_next"])
