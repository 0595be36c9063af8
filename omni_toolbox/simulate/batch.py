"""Running the closed loop: one run (:func:`simulate`) or a batch (:func:`simulate_batch`).

Both build the packed vectors of :mod:`omni_toolbox.signals` (initial state,
per-sample inputs, parameters), run the compiled closed loop of
:mod:`omni_toolbox.simulate.closed_loop` and unpack its logged outputs by their
layout. The robot starts at rest.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, Final

import numpy as np
import numpy.typing as npt

from omni_toolbox import laws
from omni_toolbox.disturbances import Disturbance, disturbance_parameters
from omni_toolbox.exceptions import ParameterError, ParameterTypeError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotArrays, RobotParams
from omni_toolbox.plant import plant_parameters
from omni_toolbox.scenarios import Scenario
from omni_toolbox.sensing import Sensing, initial_sensor_state, sensing_parameters
from omni_toolbox.signals import (
    CLOSED_LOOP_PARAMETER_LAYOUT,
    DISTURBANCE_PARAMETER_LAYOUT,
    PLANT_PARAMETER_LAYOUT,
    plant_state_layout,
)
from omni_toolbox.simulate.closed_loop import IDEAL, Structure, compiled_closed_loop
from omni_toolbox.simulate.results import BatchResults, Results
from omni_toolbox.trajectories import Trajectory, reference_matrix

if TYPE_CHECKING:
    import casadi

__all__ = ["Disturbances", "boundary_layer_ratio", "simulate", "simulate_batch"]

Array = npt.NDArray[np.float64]

Disturbances = Sequence[Disturbance] | Sequence[Sequence[Disturbance]] | npt.NDArray[np.float64]
"""What :func:`simulate_batch` accepts as disturbances."""

_N_DIST: Final = DISTURBANCE_PARAMETER_LAYOUT.size
_MAX_LOG_BYTES: Final = 4e9  # refuse logs that would not fit in memory on a small machine
_MAX_STEPS: Final = 10_000_000  # samples per run: the time grid and the reference alone are ~1 GB


def boundary_layer_ratio(gains: Gains, sample_time: float | None = None) -> tuple[float, ...]:
    """``T_s rho / Phi`` per axis (``docs/paper_equations.md``): the sampled layer needs < 2.

    ``inf`` on an axis with ``Phi = 0`` and ``rho > 0`` (pure sgn, always chatters).
    """
    t_s = gains.sample_time if sample_time is None else sample_time
    ratios = []
    for axis in gains.axes:
        if axis.phi == 0.0:
            ratios.append(math.inf if axis.rho > 0.0 else 0.0)
        else:
            ratios.append(t_s * axis.rho / axis.phi)
    return tuple(ratios)


def _check_positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ParameterError(f"{name} must be a finite number > 0, got {value!r}")
    if not math.isfinite(float(value)):
        raise ParameterError(f"{name} must be a finite number > 0, got {value!r}")
    if value <= 0:
        raise ParameterError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def _whole(name: str, value: object) -> int:
    """A whole number >= 1 (Python or NumPy integer)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ParameterError(f"{name} must be a whole number >= 1, got {value!r}")
    return int(value)


def _per_run(values: Array, batch: int, width: int, name: str) -> Array:
    values = np.atleast_2d(np.asarray(values, dtype=float))
    if values.shape == (1, width):
        return np.broadcast_to(values, (batch, width))
    if values.shape != (batch, width):
        raise ParameterError(f"{name} must describe 1 or {batch} runs, got shape {values.shape}")
    return values


def _disturbance_matrix(disturbances: Disturbances) -> Array:
    """``(1, D)`` for one shared list of disturbances, ``(B, D)`` for one list per run."""
    if isinstance(disturbances, np.ndarray):
        matrix = np.atleast_2d(np.asarray(disturbances, dtype=float))
        if matrix.ndim != 2 or matrix.shape[1] != _N_DIST or not np.all(np.isfinite(matrix)):
            raise ParameterError(
                f"a disturbance array must be finite with shape (B, {_N_DIST}) in the order "
                f"DISTURBANCE_PARAMETERS, got shape {matrix.shape}"
            )
        return matrix
    if not disturbances:
        return disturbance_parameters(())[None, :]
    rows = []
    for item in disturbances:
        if not isinstance(item, Sequence):
            return disturbance_parameters(disturbances)[None, :]  # type: ignore[arg-type]
        rows.append(disturbance_parameters(item))
    return np.array(rows)


def simulate_batch(
    controller: laws.LawKind,
    trajectory: Trajectory,
    initial_poses: npt.ArrayLike,
    *,
    robot: RobotParams,
    plant_robot: RobotParams | RobotArrays | None = None,
    gains: Gains | None = None,
    sensing: Sensing = IDEAL,
    disturbances: Disturbances = (),
    duration: float = 4.0,
    sample_time: float | None = None,
    smc_lambda: Sequence[float] | None = None,
    anti_windup: bool = True,
    substeps: int = 1,
    log_every: int = 1,
    threads: int | None = None,
) -> BatchResults:
    """Simulate ``B`` closed loops of one controller together (compiled, no Python loop).

    Parameters
    ----------
    controller : str
        A controller of :data:`omni_toolbox.controllers.CONTROLLERS`.
    trajectory : Trajectory
        The reference ``P_des(t)``, shared by the batch.
    initial_poses : array_like, shape (3,) or (B, 3)
        Initial poses; every robot starts at rest.
    robot : RobotParams
        The **nominal** robot the controller uses (eq. (35)) and the odometry.
    plant_robot : RobotParams or RobotArrays, optional
        The true robot(s); default ``robot``. A ``RobotArrays`` gives one per run.
    gains : Gains, optional
        Default :meth:`Gains.default` at ``sample_time``.
    sensing : IdealSensing or EncoderSensing
    disturbances : sequence of Disturbance, one such sequence per run, or an array
        Shared, per run, or directly the parameters ``(B, D)`` in the order
        ``disturbances.DISTURBANCE_PARAMETERS`` (from ``disturbance_parameters``).
    duration : float
        s; samples at ``t_k = k T_s`` for ``k = 0..round(duration / T_s)``.
    sample_time : float, optional
        Controller period ``T_s``, s; default ``gains.sample_time`` (or 1 ms).
    smc_lambda : 3 floats, optional
        Classical-SMC slope, 1/s; default ``sqrt(K_p)``.
    anti_windup : bool
        Back-calculation on the integral states (``laws``); True by default.
    substeps : int
        RK4 steps per sample (1 by default).
    log_every : int
        Keep every ``log_every``-th sample in the results.
    threads : int, optional
        OpenMP threads for the batch; default all cores.
    """
    if gains is None:
        gains = Gains.default(sample_time=1e-3 if sample_time is None else sample_time)
    t_s = _check_positive("sample_time", gains.sample_time if sample_time is None else sample_time)
    duration = _check_positive("duration", duration)
    substeps = _whole("substeps", substeps)
    log_every = _whole("log_every", log_every)
    plant = robot if plant_robot is None else plant_robot
    if tuple(np.unique(np.atleast_2d(plant.wheel_angles), axis=0).ravel()) != tuple(
        robot.wheel_angles
    ):
        raise ParameterError(
            "plant_robot must have the wheel layout of robot (wheel_angles "
            f"{robot.wheel_angles!r}), got {np.asarray(plant.wheel_angles).tolist()!r}"
        )
    if np.asarray(initial_poses).dtype.kind not in "iuf":
        raise ParameterTypeError(
            f"initial_poses must be real numbers (m, m, rad), got {initial_poses!r}"
        )
    poses = np.atleast_2d(np.asarray(initial_poses, dtype=float))
    if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
        raise ParameterError(
            f"initial_poses must be finite, shape (3,) or (B, 3), got {poses.shape}"
        )
    p_plant = np.atleast_2d(plant_parameters(plant))
    batch = max(poses.shape[0], p_plant.shape[0])
    poses = _per_run(poses, batch, 3, "initial_poses")
    p_plant = _per_run(p_plant, batch, PLANT_PARAMETER_LAYOUT.size, "plant_robot")
    p_dist = _per_run(_disturbance_matrix(disturbances), batch, _N_DIST, "disturbances")
    timed = dataclasses.replace(gains, sample_time=t_s)  # keeps any other field
    p_law = laws.law_parameters(robot, timed, smc_lambda=smc_lambda)
    params = CLOSED_LOOP_PARAMETER_LAYOUT.pack(
        {
            "law": p_law,
            "plant": p_plant,
            "disturbance": p_dist,
            "sensing": sensing_parameters(sensing, robot, t_s),
        }
    )

    # Leave friction and sinusoidal loads out of the compiled code when no run has them.
    dist = DISTURBANCE_PARAMETER_LAYOUT.split(p_dist)
    friction = bool(np.any(dist["friction_viscous"] != 0) or np.any(dist["friction_coulomb"] != 0))
    sine = bool(np.any(dist["sine_freq"] != 0) or np.any(dist["sine_phase"] != 0))
    structure = Structure(
        controller, sensing, tuple(robot.wheel_angles), anti_windup, substeps, friction, sine
    )
    steps = round(duration / t_s) + 1
    if steps < 2:
        raise ParameterError(
            f"duration {duration:g} s is shorter than one sample period T_s = {t_s:g} s"
        )
    if steps > _MAX_STEPS:
        raise ParameterError(
            f"duration {duration:g} s at T_s = {t_s:g} s is {steps:,} samples per run; "
            f"the limit is {_MAX_STEPS:,.0f} (shorten the run or lower the sample rate)"
        )
    t = np.arange(steps, dtype=float) * t_s
    ref = reference_matrix(trajectory, t)
    inputs = np.concatenate([t[:, None], ref], axis=1)
    output_layout = structure.output_layout
    log_bytes = 8 * batch * -(-steps // log_every) * output_layout.size
    if log_bytes > _MAX_LOG_BYTES:
        raise ParameterError(
            f"the log of {batch} runs x {steps} samples would take {log_bytes / 1e9:.1f} GB "
            f"(limit {_MAX_LOG_BYTES / 1e9:.0f} GB); pass a larger log_every or a smaller batch"
        )

    x0 = structure.state_layout.pack(
        {
            "plant": plant_state_layout(structure.n_wheels).pack(
                {"pose": poses, "velocity": np.zeros((batch, 3)), "wheel_angle": 0.0}
            ),
            "controller": _initial_controller_state(controller, poses, ref[0], p_law),
            "sensor": initial_sensor_state(sensing, poses, structure.n_wheels),
        }
    )
    stepper = compiled_closed_loop(structure)
    final, y = stepper.run(x0, inputs, params, log_every=log_every, threads=threads)
    logged = output_layout.split(y)
    kept = slice(None, None, log_every)
    return BatchResults(
        controller=controller,
        t=t[kept],
        pose=logged["pose"],
        measured_pose=logged.get("measured_pose", logged["pose"]),
        reference=ref[kept],
        s=logged["s"],
        u=logged["U"],
        voltage=logged["voltage"],
        final_state=structure.state_layout.split(final)["plant"],
        voltage_limit=robot.voltage_limit,
        sensing=sensing.kind,
        steps=steps,
    )


@lru_cache(maxsize=16)
def _mapped_initial_state(controller: laws.LawKind, batch: int) -> casadi.Function:
    """The reset of eq. (22) mapped over ``batch`` runs (built once per kind and size)."""
    return laws.parametric_initial_state_function(controller).map(batch)


def _initial_controller_state(
    controller: laws.LawKind, poses: Array, ref_0: Array, p_law: Array
) -> Array:
    """The controller states at reset for robots at rest at ``poses`` ``(B, 3)`` (eq. (22))."""
    batch, size = poses.shape[0], laws.state_size(controller)
    if not size:
        return np.zeros((batch, 0))
    x_ctrl = _mapped_initial_state(controller, batch)(
        poses.T,
        np.zeros((3, batch)),
        np.tile(ref_0[:, None], batch),
        np.tile(p_law[:, None], batch),
    )
    return np.asarray(x_ctrl).T.reshape(batch, size)


def simulate(
    controller: laws.LawKind,
    scenario: Scenario,
    *,
    robot: RobotParams,
    plant_robot: RobotParams | None = None,
    gains: Gains | None = None,
    sensing: Sensing = IDEAL,
    disturbances: Sequence[Disturbance] = (),
    duration: float | None = None,
    sample_time: float | None = None,
    smc_lambda: Sequence[float] | None = None,
    anti_windup: bool = True,
    initial_pose: Sequence[float] | None = None,
) -> Results:
    """Simulate one controller on a scenario; the robot starts at rest at its initial pose.

    ``duration`` defaults to the scenario's; ``initial_pose`` overrides the
    scenario's. Other parameters as in :func:`simulate_batch`.
    """
    batch = simulate_batch(
        controller,
        scenario.trajectory,
        scenario.initial_pose if initial_pose is None else initial_pose,
        robot=robot,
        plant_robot=plant_robot,
        gains=gains,
        sensing=sensing,
        disturbances=disturbances,
        duration=scenario.duration if duration is None else duration,
        sample_time=sample_time,
        smc_lambda=smc_lambda,
        anti_windup=anti_windup,
        threads=1,
    )
    return batch.run(0)
