"""The closed-loop simulator: one compiled run, a batch of 2,000, and a plain NumPy loop.

Cases (line scenario, 4 s at 1 kHz = 4,001 controller steps, ISMC, ideal sensing):

* a plain per-step NumPy loop (ISMC eqs. (49), (52), (35) and RK4 on
  ``omni_toolbox.model.state_derivative``), the baseline;
* ``simulate()`` with the compiled step (library already compiled), end to end,
  and the compiled loop alone (``Stepper.run``);
* a batch of 2,000 runs with random initial poses and true parameters
  (mass, inertia, armature resistance +-20 %), full logging and every 10th sample;
* the one-off cost: building the CasADi step and compiling it to C.

Targets: a single run <= 9 ms; a batch >= 4e6 controller steps/s on 2 cores.
"""

from __future__ import annotations

import dataclasses
import os
import resource
import time

import numpy as np

from benchmarks.harness import Row, median_seconds
from omni_toolbox import laws, model
from omni_toolbox import simulate as sim
from omni_toolbox.compiled import compile_stepper
from omni_toolbox.control import ISMC
from omni_toolbox.disturbances import disturbance_parameters
from omni_toolbox.gains import Gains
from omni_toolbox.integrate import rk4_step
from omni_toolbox.params import RobotParams, stack_params
from omni_toolbox.plant import plant_parameters
from omni_toolbox.scenarios import scenario
from omni_toolbox.signals import (
    CLOSED_LOOP_PARAMETER_LAYOUT,
    SENSING_PARAMETER_LAYOUT,
    closed_loop_state_layout,
)
from omni_toolbox.simulate.closed_loop import IDEAL, Structure, build_closed_loop
from omni_toolbox.trajectories import reference_matrix

BATCH = 2000


def numpy_loop(robot: RobotParams, gains: Gains, duration: float = 4.0) -> np.ndarray:
    """ISMC on the line, one sample at a time in NumPy: the baseline the compiled code replaces."""
    case = scenario("line")
    t_s = gains.sample_time
    steps = round(duration / t_s) + 1
    ref = reference_matrix(case.trajectory, np.arange(steps) * t_s)
    kp, kd = np.array(gains.column("kp")), np.array(gains.column("kd"))
    rho, phi = np.array(gains.column("rho")), np.array(gains.column("phi"))
    x = np.concatenate([case.initial_pose, np.zeros(3)])
    integral = np.zeros(3)
    s0 = kd * (ref[0, :3] - x[:3]) + ref[0, 3:6] - x[3:]
    poses = np.empty((steps, 3))
    for k in range(steps):
        e, e_dot = ref[k, :3] - x[:3], ref[k, 3:6] - x[3:]
        s = e_dot + kd * e + kp * integral - s0  # eq. (49)
        u = -kp * e - kd * e_dot - rho * np.clip(s / phi, -1, 1)  # eq. (52)
        damping, input_matrix = model.dynamics_matrices(robot, x[2])
        command = np.linalg.solve(input_matrix, ref[k, 6:] - damping @ x[3:] - u)  # eq. (35)
        voltage = np.clip(command, -robot.voltage_limit, robot.voltage_limit)
        integral = integral + t_s * (e + input_matrix @ (voltage - command) / kp)
        poses[k] = x[:3]
        x = rk4_step(
            lambda state, t, u=voltage: model.state_derivative(robot, state, u), x, 0.0, t_s
        )
    return poses


def _random_batch(robot: RobotParams, rng: np.random.Generator):  # type: ignore[no-untyped-def]
    plants = [
        dataclasses.replace(
            robot,
            mass=robot.mass * rng.uniform(0.8, 1.2),
            inertia=robot.inertia * rng.uniform(0.8, 1.2),
            armature_resistance=robot.armature_resistance * rng.uniform(0.8, 1.2),
        )
        for _ in range(BATCH)
    ]
    poses = np.array(scenario("line").initial_pose) + rng.normal(size=(BATCH, 3)) * [
        0.05,
        0.05,
        0.1,
    ]
    return stack_params(plants), poses


def run() -> list[Row]:
    robot, gains = RobotParams.default(), Gains.default()
    line = scenario("line")
    steps = round(line.duration / gains.sample_time) + 1

    # One-off cost: the SX closed-loop step and its C compilation (no cache).
    start = time.perf_counter()
    step = build_closed_loop.__wrapped__(  # uncached build of the CasADi function
        Structure("ismc", IDEAL, robot.wheel_angles, True, 1, False, False)
    )
    build = time.perf_counter() - start
    compile_seconds = compile_stepper(step, cache=False).compile_seconds

    sim.simulate("ismc", line, robot=robot)  # warm: compiled and cached
    reference = numpy_loop(robot, gains)
    compiled = sim.simulate("ismc", line, robot=robot)
    agreement = float(np.max(np.abs(compiled.pose - reference)))
    loop = median_seconds(lambda: numpy_loop(robot, gains), repeat=3)
    single = median_seconds(lambda: sim.simulate("ismc", line, robot=robot), repeat=21)
    stepper = compile_stepper(step)
    t = np.arange(steps) * gains.sample_time
    inputs = np.concatenate([t[:, None], reference_matrix(line.trajectory, t)], axis=1)
    init = laws.parametric_initial_state_function("ismc")
    p_law = laws.law_parameters(robot, gains)
    x_ctrl = np.asarray(init(line.initial_pose, np.zeros(3), inputs[0, 1:], p_law)).ravel()
    x0 = closed_loop_state_layout("ismc", "ideal", robot.n_wheels).pack(
        {"plant": np.concatenate([line.initial_pose, np.zeros(6)]), "controller": x_ctrl}
    )
    params = CLOSED_LOOP_PARAMETER_LAYOUT.pack(
        {
            "law": p_law,
            "plant": plant_parameters(robot),
            "disturbance": disturbance_parameters(()),
            "sensing": np.zeros(SENSING_PARAMETER_LAYOUT.size),
        }
    )[None, :]
    core = median_seconds(lambda: stepper.run(x0[None, :], inputs, params, threads=1), repeat=21)

    controller = ISMC(robot, gains)
    measured = np.zeros((1000, 3))
    controller.reset(measured, measured, np.tile(inputs[0, 1:], (1000, 1)))
    ref0 = inputs[0, 1:]
    per_step = median_seconds(
        lambda: controller.step(0.0, measured, measured, ref0[:3], ref0[3:6], ref0[6:]), repeat=51
    )

    rng = np.random.default_rng(0)
    plants, poses = _random_batch(robot, rng)
    threads = os.cpu_count() or 1

    def batch(log_every: int) -> float:
        return median_seconds(
            lambda: sim.simulate_batch(
                "ismc", line.trajectory, poses, robot=robot, plant_robot=plants, log_every=log_every
            ),
            repeat=3,
        )

    full, tenth = batch(1), batch(10)
    total = BATCH * steps
    # CPU time per step is less sensitive to other work on the machine than wall time.
    before = resource.getrusage(resource.RUSAGE_SELF)
    sim.simulate_batch(
        "ismc", line.trajectory, poses, robot=robot, plant_robot=plants, log_every=10
    )
    after = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    load = os.getloadavg()[0]
    return [
        Row(
            "load average at the end", load, "", f"{threads} cores; other work skews the batch rows"
        ),
        Row("NumPy per-step loop, 1 run", loop * 1e3, "ms", f"{steps} steps; baseline"),
        Row(
            "simulate(), 1 run, compiled",
            single * 1e3,
            "ms",
            f"target <= 9 ms; {loop / single:.0f}x NumPy loop; |pose diff| {agreement:.0e} m",
        ),
        Row("compiled loop alone, 1 run", core * 1e3, "ms", f"{loop / core:.0f}x the NumPy loop"),
        Row(
            f"batch {BATCH}, full log",
            total / full / 1e6,
            "Msteps/s",
            f"{full:.2f} s; target >= 4 Msteps/s; {threads} threads",
        ),
        Row(
            f"batch {BATCH}, every 10th sample",
            total / tenth / 1e6,
            "Msteps/s",
            f"{tenth:.2f} s; {total / tenth * loop / steps:.0f}x the NumPy loop rate",
        ),
        Row(
            f"batch {BATCH}, per CPU-second",
            total / cpu / 1e6,
            "Msteps/s",
            f"{cpu / total * 1e9:.0f} ns of CPU per step (all threads)",
        ),
        Row(
            "control.ISMC.step, 1000 robots",
            per_step * 1e6,
            "us",
            f"{1000 / per_step / 1e6:.1f} Msteps/s incl. Python overhead",
        ),
        Row("build CasADi closed-loop step", build * 1e3, "ms", "once per structure"),
        Row(
            "generate C + cc -O2", compile_seconds * 1e3, "ms", "once per structure; cached on disk"
        ),
    ]
