"""The bit-accurate model in closed loop on campaign plants, counting its events.

:func:`campaign_events` draws plants as the robustness campaign does
(:func:`omni_toolbox.robustness.sampling.sample_campaign`: every uncertain
parameter within its relative error, initial poses spread about the scenario's),
closes the loop of each with the fixed-point model (:mod:`.model`, equal to the C
bit for bit) on the true plant of eq. (9) (one RK4 step per sample, no loads),
and returns the model's :class:`~.model.Events` over every step: the values
outside their analysed range or ``int32`` (must be none), the intended
saturations, and the steps rejected as outside the operating range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
from omni_toolbox.codegen.fixed.lowering.model import Events
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = ["CampaignRun", "campaign_events"]


@dataclass(frozen=True)
class CampaignRun:
    """Events of a Monte Carlo run and the largest final position error, m."""

    plants: int
    steps: int
    events: Events
    final_error: float


def campaign_events(
    law: FixedLaw,
    robot: RobotParams,
    gains: Gains,
    *,
    scenario: str = "line",
    samples: int = 1000,
    duration: float | None = None,
    seed: int = 0,
    uncertainty: UncertaintySpec | None = None,
) -> CampaignRun:
    """Run ``samples`` campaign plants on ``scenario`` for ``duration`` s (module docstring)."""
    from omni_toolbox.disturbances import disturbance_parameters
    from omni_toolbox.plant import plant_parameters, step_function
    from omni_toolbox.robustness.sampling import sample_campaign
    from omni_toolbox.scenarios import SCENARIOS

    case = SCENARIOS[scenario]
    spec = uncertainty if uncertainty is not None else UncertaintySpec.default()
    drawn = sample_campaign(spec, case, samples=samples, seed=seed)
    p_plant = plant_parameters(drawn.plants(robot)).T
    p_dist = np.repeat(np.asarray(disturbance_parameters(()))[:, None], samples, axis=1)
    n = robot.n_wheels
    plant = step_function(robot.wheel_angles).map(samples)
    t_s = gains.sample_time
    steps = round((duration if duration is not None else case.duration) / t_s)
    state = np.zeros((6 + n, samples))
    state[:3] = drawn.initial_poses.T
    x = np.zeros((samples, law.n_state), dtype=np.int64)
    events = Events()
    for k in range(steps):
        t = k * t_s
        reference = case.trajectory.evaluate(t)
        ref = np.concatenate([reference.pose, reference.velocity, reference.acceleration])
        pose = law.to_int("pose", state[:3].T)
        velocity = law.to_int("velocity", state[3:6].T)
        refs = law.to_int("ref", np.repeat(ref[None, :], samples, axis=0))
        if k == 0:
            _, x = law.evaluate_reset(pose, velocity, refs, x)
        _, voltage, _, x = law.evaluate_step(x, pose, velocity, refs, events=events)
        volts = (voltage / 2.0**law.voltage_frac).T
        state = np.asarray(plant(state, volts, t, t_s, p_plant, p_dist))
    final = case.trajectory.evaluate(steps * t_s).pose
    error = float(np.max(np.hypot(state[0] - final[0], state[1] - final[1])))
    return CampaignRun(plants=samples, steps=steps, events=events, final_error=error)
