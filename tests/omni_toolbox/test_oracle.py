"""An independent oracle for the whole closed loop: the laws written again in plain NumPy.

``omni_toolbox.laws`` is the single CasADi definition behind the Python controllers,
the compiled simulator and the C export, so those are checked against each other
elsewhere. Here the ISMC (eqs. (47)-(52), surface (49)), the PID (eqs. (36)-(37)),
eq. (35), the voltage limit and the back-calculation anti-windup are written from
``docs/paper_equations.md`` and the ``laws`` docstring, and the plant is RK4 of
``model.state_derivative`` with the voltage held over each sample. The compiled
simulator must agree, with a mismatched plant, a load and saturation.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from omni_toolbox import model
from omni_toolbox.disturbances import ConstantLoad, disturbance_parameters, world_load
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import scenario
from omni_toolbox.simulate import simulate_batch
from omni_toolbox.trajectories import reference_matrix

DURATION = 0.5  # s: covers the saturated start and the entry into the boundary layer
ROBOT = RobotParams.default()
PLANT = dataclasses.replace(
    ROBOT, mass=7.2, inertia=0.07, armature_resistance=8.0, voltage_limit=20.0
)
LOAD = [ConstantLoad(fx=3.0, fy=-2.0, m=0.5)]


def numpy_closed_loop(kind: str, name: str, robot: RobotParams, plant: RobotParams, gains: Gains):  # type: ignore[no-untyped-def]
    case = scenario(name)
    t_s = gains.sample_time
    steps = round(DURATION / t_s) + 1
    t = np.arange(steps) * t_s
    ref = reference_matrix(case.trajectory, t)
    kp, kd, rho, phi = (np.array(gains.column(k)) for k in ("kp", "kd", "rho", "phi"))
    kp_pid, ki_pid, kd_pid = (np.array(gains.column(k)) for k in ("kp_pid", "ki_pid", "kd_pid"))
    load = disturbance_parameters(LOAD)
    x = np.concatenate([case.initial_pose, np.zeros(3)])  # at rest
    integral = np.zeros(3)
    s0 = kd * (ref[0, :3] - x[:3]) + (ref[0, 3:6] - x[3:])  # eq. (49): s(0) = 0
    poses, surfaces, voltages = [], [], []
    for k in range(steps):
        pose, velocity = x[:3], x[3:]
        e, e_dot = ref[k, :3] - pose, ref[k, 3:6] - velocity  # eq. (30)
        if kind == "ismc":
            s = e_dot + kd * e + kp * integral - s0  # eq. (49)
            u = -kp * e - kd * e_dot - rho * np.clip(s / phi, -1, 1)  # eq. (52)
            k_aw = kp
        else:
            s = integral.copy()
            u = -kp_pid * e - kd_pid * e_dot - ki_pid * integral  # eq. (36)
            k_aw = np.sqrt(ki_pid * kd_pid)
        damping, input_matrix = model.dynamics_matrices(robot, pose[2])
        wanted = model.input_allocation(robot, pose[2]) @ (ref[k, 6:9] - damping @ velocity - u)
        voltage = np.clip(wanted, -robot.voltage_limit, robot.voltage_limit)  # eq. (35) + limit
        # Back-calculation: integrate the acceleration the saturated voltages achieve.
        integral = integral + t_s * (e + input_matrix @ (voltage - wanted) / k_aw)
        poses.append(pose.copy())
        surfaces.append(s)
        voltages.append(voltage)
        held = np.clip(voltage, -plant.voltage_limit, plant.voltage_limit)

        def f(state: np.ndarray, time: float) -> np.ndarray:
            return model.state_derivative(plant, state, held, world_load(time, load))  # noqa: B023

        k1 = f(x, t[k])
        k2 = f(x + 0.5 * t_s * k1, t[k] + 0.5 * t_s)
        k3 = f(x + 0.5 * t_s * k2, t[k] + 0.5 * t_s)
        k4 = f(x + t_s * k3, t[k] + t_s)
        x = x + t_s / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(poses), np.array(surfaces), np.array(voltages)


@pytest.mark.parametrize("kind", ["ismc", "pid"])
@pytest.mark.parametrize("name", ["line", "circle"])
@pytest.mark.parametrize("wheels", [3, 4])
def test_compiled_simulator_matches_the_numpy_oracle(kind: str, name: str, wheels: int) -> None:
    robot, plant = ROBOT, PLANT
    if wheels == 4:
        angles = (0.1, 1.5, 3.3, 4.9)  # irregular: exercises the minimum-norm allocation
        robot = dataclasses.replace(ROBOT, wheel_angles=angles)
        plant = dataclasses.replace(PLANT, wheel_angles=angles)
    gains = Gains.default()
    case = scenario(name)
    compiled = simulate_batch(
        kind,  # type: ignore[arg-type]
        case.trajectory,
        case.initial_pose,
        robot=robot,
        plant_robot=plant,
        gains=gains,
        disturbances=LOAD,
        duration=DURATION,
    )
    poses, surfaces, voltages = numpy_closed_loop(kind, name, robot, plant, gains)
    # The start saturates: the check covers the voltage limit and the anti-windup.
    assert np.mean(np.abs(voltages) >= robot.voltage_limit - 1e-9) > 0.01
    np.testing.assert_allclose(compiled.pose[0], poses, rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled.s[0], surfaces, rtol=0, atol=1e-10)
    np.testing.assert_allclose(compiled.voltage[0], voltages, rtol=0, atol=1e-9)
