"""Software in the loop: the compiled controller closes the loop on the plant of eq. (9).

For each of the paper's scenarios (:data:`omni_toolbox.scenarios.SCENARIOS`)
the compiled ``<api>_reset``/``<api>_step`` control the project's plant
(:func:`omni_toolbox.codegen.plant.plant_step_function`: one RK4 step of
``T_s`` per sample, voltage held), the robot starting at rest at the
scenario's initial pose. The reference run is the project's compiled
closed-loop simulator (:func:`omni_toolbox.simulate.simulate`, ideal sensing,
no loads) with the same law, robot and gains. The largest difference of the
position error ``P_des - P_w`` over the run must be at most
:data:`~omni_toolbox.codegen.checks.SIL_LIMITS` (1e-9 m in double; 1e-5 m in
float, our choice: single precision cannot do 1e-9).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.checks import SIL_LIMITS, Check
from omni_toolbox.codegen.harness import CompiledController
from omni_toolbox.codegen.plant import PLANT_STATE, plant_step_function
from omni_toolbox.conventions import AXES
from omni_toolbox.scenarios import SCENARIOS
from omni_toolbox.signals import REFERENCE_LAYOUT
from omni_toolbox.simulate import Results, simulate

__all__ = ["POSITION", "controller_loop", "software_in_the_loop"]

Array = npt.NDArray[np.float64]

POSITION = slice(AXES.index("x"), AXES.index("y") + 1)
"""The position ``(x, y)`` within a pose or a pose error."""


def controller_loop(compiled: CompiledController, run: Results) -> Array:
    """Position errors ``(N, 2)`` of the compiled controller on the plant.

    The loop follows the reference of the simulated ``run`` at its instants,
    from the same initial pose, at rest; the error at sample ``k`` is taken
    before the step, as the simulator logs it.
    """
    spec = compiled.result.spec
    step = plant_step_function(spec.robot, spec.gains.sample_time)
    state = PLANT_STATE.pack({"pose": run.pose[0], "velocity": 0.0})[None, :]
    states = compiled.states(1)
    errors = np.empty((len(run.t), 2))
    desired = REFERENCE_LAYOUT.slice("position")
    for k, ref in enumerate(run.reference[:, None, :]):
        pose, velocity = (
            state[:, PLANT_STATE.slice("pose")],
            state[:, PLANT_STATE.slice("velocity")],
        )
        errors[k] = ref[0, desired][POSITION] - pose[0, POSITION]
        if k == 0:
            compiled.api_reset(states, pose, velocity, ref)
        voltage, _ = compiled.api_step(states, pose, velocity, ref)
        state = np.asarray(step(state[0], voltage[0])).T
    return errors


def software_in_the_loop(compiled: CompiledController, names: Sequence[str]) -> list[Check]:
    """The software-in-the-loop checks of ``compiled`` on the scenarios ``names``."""
    spec = compiled.result.spec
    checks = []
    for name in names:
        run = simulate(spec.kind, SCENARIOS[name], robot=spec.robot, gains=spec.gains)
        errors = controller_loop(compiled, run)
        difference = float(np.max(np.abs(errors - run.error[:, POSITION])))
        limit = SIL_LIMITS[spec.real]
        checks.append(Check(f"SIL {name}: |e_C - e_simulator| (position)", difference, limit, "m"))
        final = float(np.hypot(*errors[-1]))
        checks.append(Check(f"SIL {name}: final position error", final, None, "m"))
    return checks
