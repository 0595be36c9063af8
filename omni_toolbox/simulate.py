"""Sampled-data closed-loop simulation: controller at ``T_s``, plant of eq. (9) by RK4.

One sample ``k`` of the closed loop (:func:`closed_loop_function`) is:

1. sensing (:mod:`omni_toolbox.sensing`) of the true plant state at ``t_k``;
2. the control law (:mod:`omni_toolbox.laws`) on the measurement and ``P_des(t_k)``;
3. the plant of eq. (9) with the **true** parameters (which may differ from the
   controller's nominal ones), the voltage held over ``[t_k, t_k + T_s)`` (ZOH)
   and clipped at the true robot's limit, world loads and wheel friction
   (:mod:`omni_toolbox.disturbances`), integrated by one classical RK4 step of
   length ``T_s`` (``substeps`` RK4 steps if asked).

The step is a CasADi SX function, compiled to C with a batched time loop by
:mod:`omni_toolbox.compiled`; gains, parameters, disturbances and the initial
state are inputs, so one compiled library serves every run of a structure
(law kind, sensing kind, wheel layout). The plant state is
``[P_w, P_w', phi]``: pose, velocity (``conventions.STATE``) and the wheel
angles ``phi`` (rad, for the encoders). The robot starts at rest.

Vector orders: :data:`PLANT_PARAMETERS`, ``laws.LAW_PARAMETERS``,
``disturbances.DISTURBANCE_PARAMETERS``, ``sensing.SENSING_PARAMETERS``.
"""

from __future__ import annotations

import dataclasses
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Final

import numpy as np
import numpy.typing as npt

from omni_toolbox import laws
from omni_toolbox.compiled import Stepper, compile_stepper
from omni_toolbox.conventions import wheel_names
from omni_toolbox.disturbances import (
    DISTURBANCE_PARAMETERS,
    Disturbance,
    disturbance_parameters,
    friction_expression,
    world_load_expression,
)
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotArrays, RobotParams
from omni_toolbox.scenarios import Scenario
from omni_toolbox.sensing import (
    SENSING_PARAMETERS,
    IdealSensing,
    Sensing,
    initial_sensor_state,
    measure_expression,
    sensing_parameters,
    sensor_state_size,
)
from omni_toolbox.trajectories import Trajectory, reference_matrix

if TYPE_CHECKING:
    import casadi

__all__ = [
    "CSV_COLUMNS",
    "IDEAL",
    "PLANT_PARAMETERS",
    "BatchResults",
    "Results",
    "boundary_layer_ratio",
    "closed_loop_function",
    "plant_function",
    "plant_parameters",
    "simulate",
    "simulate_batch",
    "write_csv",
]

Array = npt.NDArray[np.float64]

Disturbances = Sequence[Disturbance] | Sequence[Sequence[Disturbance]] | npt.NDArray[np.float64]
"""What :func:`simulate_batch` accepts as disturbances."""

IDEAL: Final = IdealSensing()
"""The default sensing: the controller sees the true state."""

PLANT_PARAMETERS: Final = (
    "mass",
    "inertia",
    "body_radius",
    "wheel_radius",
    "force_gain",
    "damping_gain",
    "voltage_limit",
)
"""Order of the true-plant parameter vector."""

CSV_COLUMNS: Final = (
    "controller",
    "t",
    "x",
    "y",
    "theta",
    "x_des",
    "y_des",
    "theta_des",
    "e_x",
    "e_y",
    "e_theta",
    "s_x",
    "s_y",
    "s_theta",
)
"""The first CSV columns; ``u_1, ..., u_n`` follow, then ``x_meas, y_meas, theta_meas``
with encoder sensing."""


def plant_parameters(robot: RobotParams | RobotArrays) -> Array:
    """True-plant vector(s) in the order :data:`PLANT_PARAMETERS`: ``(7,)`` or ``(B, 7)``."""
    columns = [np.asarray(getattr(robot, name), dtype=float) for name in PLANT_PARAMETERS]
    return np.stack(np.broadcast_arrays(*columns), axis=-1)


# -- the plant, eq. (9) ---------------------------------------------------------------


def _plant_derivative(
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
    """``[P_w', P_w'', phi']`` from eq. (9) written through the wheel forces (eqs. (3)-(8)).

    Rim speeds ``v = (R B_k)^T P_w'`` (eq. (5)), traction
    ``f = g_f u - g_d v + f_fric`` (eq. (8) with the gear ratio folded into
    ``g_f, g_d``), then ``P_w'' = H (R B_k f + [F_x, F_y, M])`` (eq. (4)).
    This equals ``A_w P_w' + B_w U_C`` (tested against :mod:`omni_toolbox.model`).
    ``friction`` and ``sine`` False leave those terms out of the code (their
    parameters are then ignored): ``tanh`` and ``sin`` are the costliest operations.
    """
    import casadi as ca

    mass, inertia, arm, radius, g_f, g_d, limit = (p_plant[i] for i in range(7))
    velocity = state[3:6]
    c, s = ca.cos(state[2]), ca.sin(state[2])
    body_x = c * velocity[0] + s * velocity[1]
    body_y = -s * velocity[0] + c * velocity[1]
    cosines = [float(np.cos(d)) for d in wheel_angles]
    sines = [float(np.sin(d)) for d in wheel_angles]
    rim = [
        cd * body_x + sd * body_y + arm * velocity[2] for cd, sd in zip(cosines, sines, strict=True)
    ]
    rim_speed = ca.vertcat(*rim)
    applied = ca.fmin(ca.fmax(voltage, -limit), limit)  # the drive's own limit
    force = g_f * applied - g_d * rim_speed
    if friction:
        force = force + friction_expression(rim_speed, p_dist)
    f_x = sum((cd * force[i] for i, cd in enumerate(cosines)), ca.SX(0))
    f_y = sum((sd * force[i] for i, sd in enumerate(sines)), ca.SX(0))
    moment = arm * sum((force[i] for i in range(len(cosines))), ca.SX(0))
    load = world_load_expression(t, p_dist, sine=sine)
    # Reciprocals: shared by the RK4 stages once common subexpressions are merged.
    per_mass, per_inertia, per_radius = 1.0 / mass, 1.0 / inertia, 1.0 / radius
    accel = ca.vertcat(
        (c * f_x - s * f_y + load[0]) * per_mass,
        (s * f_x + c * f_y + load[1]) * per_mass,
        (moment + load[2]) * per_inertia,
    )
    return ca.vertcat(velocity, accel, rim_speed * per_radius)


def plant_function(wheel_angles: Sequence[float]) -> casadi.Function:
    """The plant as a CasADi function ``(state, voltage, t, p_plant, p_dist) -> state_dot``.

    ``state = [x, y, theta, x', y', theta', phi_1..phi_n]``.
    """
    import casadi as ca

    n = len(wheel_angles)
    state, voltage, t = ca.SX.sym("state", 6 + n), ca.SX.sym("voltage", n), ca.SX.sym("t")
    p_plant = ca.SX.sym("p_plant", len(PLANT_PARAMETERS))
    p_dist = ca.SX.sym("p_dist", len(DISTURBANCE_PARAMETERS))
    derivative = _plant_derivative(wheel_angles, state, voltage, t, p_plant, p_dist)
    return ca.Function(
        "plant",
        [state, voltage, t, p_plant, p_dist],
        [derivative],
        ["state", "voltage", "t", "p_plant", "p_dist"],
        ["state_dot"],
    )


def _rk4(derivative, state, t, h, substeps: int):
    step = h / substeps
    for i in range(substeps):
        start = t + i * step
        k_1 = derivative(state, start)
        k_2 = derivative(state + 0.5 * step * k_1, start + 0.5 * step)
        k_3 = derivative(state + 0.5 * step * k_2, start + 0.5 * step)
        k_4 = derivative(state + step * k_3, start + step)
        state = state + (step / 6.0) * (k_1 + 2.0 * k_2 + 2.0 * k_3 + k_4)
    return state


@dataclass(frozen=True, slots=True)
class _Layout:
    kind: str
    sensing: Sensing
    wheel_angles: tuple[float, ...]
    anti_windup: bool
    substeps: int
    friction: bool = True
    sine: bool = True

    @property
    def n_wheels(self) -> int:
        return len(self.wheel_angles)

    @property
    def sizes(self) -> tuple[int, int, int]:
        """Plant, controller and sensor state sizes."""
        n = self.n_wheels
        return 6 + n, laws.state_size(self.kind), sensor_state_size(self.sensing, n)  # type: ignore[arg-type]


_N_LAW, _N_PLANT = len(laws.LAW_PARAMETERS), len(PLANT_PARAMETERS)
_N_DIST, _N_SENSE = len(DISTURBANCE_PARAMETERS), len(SENSING_PARAMETERS)
_N_INPUT = 1 + 9  # [t, P_des, P_des', P_des'']
_MAX_LOG_BYTES = 4e9  # refuse logs that would not fit in memory on a small machine
_MAX_STEPS = 10_000_000  # samples per run: the time grid and the reference alone are ~1 GB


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
    layout = _Layout(kind, sensing, angles, anti_windup, substeps, friction, sine)
    return _closed_loop(layout)


@lru_cache(maxsize=32)
def _closed_loop(layout: _Layout) -> casadi.Function:
    import casadi as ca

    n_plant, n_ctrl, n_sense = layout.sizes
    angles = layout.wheel_angles
    state = ca.SX.sym("X", n_plant + n_ctrl + n_sense)
    u = ca.SX.sym("u", _N_INPUT)
    p = ca.SX.sym("p", _N_LAW + _N_PLANT + _N_DIST + _N_SENSE)
    p_law = p[0:_N_LAW]
    p_plant = p[_N_LAW : _N_LAW + _N_PLANT]
    p_dist = p[_N_LAW + _N_PLANT : _N_LAW + _N_PLANT + _N_DIST]
    p_sense = p[_N_LAW + _N_PLANT + _N_DIST :]
    plant = state[0:n_plant]
    ctrl = state[n_plant : n_plant + n_ctrl]
    sensor = state[n_plant + n_ctrl :]
    t, ref = u[0], u[1:]

    def nominal(theta, velocity, voltage):
        return laws.nominal_acceleration(angles, theta, velocity, voltage, p_law)

    pose_m, velocity_m, sensor_next = measure_expression(
        layout.sensing, angles, sensor, plant[0:3], plant[3:6], plant[6:], p_sense, nominal
    )
    law = laws.parametric_law_function(layout.kind, angles, anti_windup=layout.anti_windup)  # type: ignore[arg-type]
    voltage, s, ctrl_next, _, _, big_u = law(ctrl, pose_m, velocity_m, ref, p_law)
    if n_sense:
        n = layout.n_wheels
        sensor_next = ca.vertcat(sensor_next[: n_sense - n], voltage)
    h = p_law[laws.LAW_PARAMETERS.index("sample_time")]

    def derivative(x, time):
        return _plant_derivative(
            angles, x, voltage, time, p_plant, p_dist, friction=layout.friction, sine=layout.sine
        )

    plant_next = _rk4(derivative, plant, t, h, layout.substeps)
    # The measured pose is logged only when it differs from the true one (encoders).
    measured = pose_m if n_sense else ca.SX(0, 1)
    output = ca.vertcat(plant[0:3], s, big_u, voltage, measured)
    # Merge common subexpressions (the law's cos/sin of theta and RK4's first stage,
    # the clipped voltages, the reciprocals): about 10 % fewer operations.
    outputs = ca.cse([ca.vertcat(plant_next, ctrl_next, sensor_next), output])
    step = ca.Function(
        f"omni_{layout.kind}_{layout.sensing.kind}_{layout.n_wheels}",
        [state, u, p],
        outputs,
        ["X", "u", "p"],
        ["X_next", "y"],
    )
    return step


@lru_cache(maxsize=32)
def _stepper(layout: _Layout) -> Stepper:
    return compile_stepper(_closed_loop(layout))


# -- results -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Results:
    """One simulated run, sampled at the controller's instants ``t_k``.

    Attributes
    ----------
    controller : str
    t : ndarray, shape (N,)
        s.
    pose : ndarray, shape (N, 3)
        True ``[x, y, theta]`` (m, m, rad).
    measured_pose : ndarray, shape (N, 3)
        What the controller saw (equal to ``pose`` with ideal sensing).
    reference : ndarray, shape (N, 9)
        ``[P_des, P_des', P_des'']`` (``conventions.REFERENCE``).
    error : ndarray, shape (N, 3)
        True tracking error ``P_des - P_w`` (eq. (30)).
    s : ndarray, shape (N, 3)
        Sliding variable (ISMC, SMC) or ``int e`` (PID).
    u : ndarray, shape (N, 3)
        Outer-loop acceleration ``U`` of eq. (33) as commanded.
    voltage : ndarray, shape (N, n)
        Wheel voltages ``U_C`` (V) as commanded by the controller (after its saturation).
    voltage_limit : float
        The controller's voltage limit, V.
    sensing : str
        ``"ideal"`` or ``"encoder"``.
    """

    controller: str
    t: Array
    pose: Array
    measured_pose: Array
    reference: Array
    error: Array
    s: Array
    u: Array
    voltage: Array
    voltage_limit: float
    sensing: str

    @property
    def sample_time(self) -> float:
        """Spacing of ``t``, s."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else math.nan

    def columns(self) -> tuple[str, ...]:
        """CSV header: :data:`CSV_COLUMNS`, ``u_1..u_n``, and measured pose with encoders."""
        extra = ("x_meas", "y_meas", "theta_meas") if self.sensing != "ideal" else ()
        return CSV_COLUMNS + wheel_names(self.voltage.shape[1]) + extra

    def table(self) -> Array:
        """The numeric CSV columns (all but ``controller``) as one array, shape (N, columns - 1)."""
        parts = [
            self.t[:, None],
            self.pose,
            self.reference[:, 0:3],
            self.error,
            self.s,
            self.voltage,
        ]
        if self.sensing != "ideal":
            parts.append(self.measured_pose)
        return np.concatenate(parts, axis=1)

    def to_csv(self, path: str | Path | None = None, *, header: bool = True) -> str:
        """Write the run as CSV (columns :meth:`columns`, SI units, theta in rad).

        Returns the text; also writes it to ``path`` when given.
        """
        stream = io.StringIO()
        if header:
            stream.write(",".join(self.columns()) + "\n")
        rows = self.table()
        np.savetxt(stream, rows, delimiter=",", fmt="%.10g")
        body = stream.getvalue()
        lines = body.splitlines(keepends=True)
        start = 1 if header else 0
        text = "".join(lines[:start]) + "".join(
            f"{self.controller},{line}" for line in lines[start:]
        )
        if path is not None:
            Path(path).write_text(text)
        return text


def write_csv(results: Sequence[Results], path: str | Path) -> None:
    """Write several runs (e.g. PID and ISMC) to one CSV, one header, rows in order."""
    if not results:
        raise ParameterError("write_csv needs at least one result")
    headers = {r.columns() for r in results}
    if len(headers) != 1:
        raise ParameterError("write_csv: the runs have different columns (wheel count or sensing)")
    text = results[0].to_csv() + "".join(r.to_csv(header=False) for r in results[1:])
    Path(path).write_text(text)


@dataclass(frozen=True)
class BatchResults:
    """``B`` runs of one controller, each array with a leading batch axis.

    ``t`` has shape ``(N,)`` (every ``log_every``-th sample); ``pose``,
    ``measured_pose``, ``error``, ``s``, ``u`` have shape ``(B, N, 3)``,
    ``voltage`` ``(B, N, n)``; ``reference`` ``(N, 9)``; ``final_state`` is the
    plant state ``[P_w, P_w', phi]`` after the last sample, ``(B, 6 + n)``.
    ``error`` is computed on first access (a large batch need not pay for it).
    """

    controller: str
    t: Array
    pose: Array
    measured_pose: Array
    reference: Array
    s: Array
    u: Array
    voltage: Array
    final_state: Array
    voltage_limit: float
    sensing: str
    steps: int
    """Controller steps per run."""

    @cached_property
    def error(self) -> Array:
        """True tracking error ``P_des - P_w`` (eq. (30)), ``(B, N, 3)``."""
        return self.reference[None, :, 0:3] - self.pose

    def run(self, index: int) -> Results:
        """Run ``index`` as :class:`Results`."""
        return Results(
            controller=self.controller,
            t=self.t,
            pose=self.pose[index],
            measured_pose=self.measured_pose[index],
            reference=self.reference,
            error=self.reference[:, 0:3] - self.pose[index],
            s=self.s[index],
            u=self.u[index],
            voltage=self.voltage[index],
            voltage_limit=self.voltage_limit,
            sensing=self.sensing,
        )


# -- running ------------------------------------------------------------------------------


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
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ParameterError(f"{name} must be a finite number > 0, got {value!r}")
    if value <= 0:
        raise ParameterError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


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
    controller : {"ismc", "pid", "smc"}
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
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ParameterError(f"substeps must be a whole number >= 1, got {substeps!r}")
    if isinstance(log_every, bool) or not isinstance(log_every, int) or log_every < 1:
        raise ParameterError(f"log_every must be a whole number >= 1, got {log_every!r}")
    plant = robot if plant_robot is None else plant_robot
    if tuple(np.unique(np.atleast_2d(plant.wheel_angles), axis=0).ravel()) != tuple(
        robot.wheel_angles
    ):
        raise ParameterError(
            "plant_robot must have the wheel layout of robot (wheel_angles "
            f"{robot.wheel_angles!r}), got {np.asarray(plant.wheel_angles).tolist()!r}"
        )
    poses = np.atleast_2d(np.asarray(initial_poses, dtype=float))
    if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
        raise ParameterError(
            f"initial_poses must be finite, shape (3,) or (B, 3), got {poses.shape}"
        )
    p_plant = np.atleast_2d(plant_parameters(plant))
    batch = max(poses.shape[0], p_plant.shape[0])
    poses = _per_run(poses, batch, 3, "initial_poses")
    p_plant = _per_run(p_plant, batch, _N_PLANT, "plant_robot")
    p_dist = _per_run(_disturbance_matrix(disturbances), batch, _N_DIST, "disturbances")
    timed = dataclasses.replace(gains, sample_time=t_s)  # keeps any other field
    p_law = laws.law_parameters(robot, timed, smc_lambda=smc_lambda)
    p_sense = sensing_parameters(sensing, robot, t_s)
    params = np.concatenate(
        [
            np.broadcast_to(p_law, (batch, _N_LAW)),
            p_plant,
            p_dist,
            np.broadcast_to(p_sense, (batch, _N_SENSE)),
        ],
        axis=1,
    )

    # Leave friction and sinusoidal loads out of the compiled code when no run has them.
    friction = bool(
        np.any(p_dist[:, DISTURBANCE_PARAMETERS.index("friction_viscous")] != 0)
    ) or bool(np.any(p_dist[:, DISTURBANCE_PARAMETERS.index("friction_coulomb")] != 0))
    sine = bool(np.any(p_dist[:, DISTURBANCE_PARAMETERS.index("sine_freq")] != 0)) or bool(
        np.any(p_dist[:, DISTURBANCE_PARAMETERS.index("sine_phase")] != 0)
    )
    layout = _Layout(
        controller, sensing, tuple(robot.wheel_angles), anti_windup, substeps, friction, sine
    )
    n_plant, n_ctrl, n_sense = layout.sizes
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
    log_bytes = 8 * batch * -(-steps // log_every) * (12 + layout.n_wheels)
    if log_bytes > _MAX_LOG_BYTES:
        raise ParameterError(
            f"the log of {batch} runs x {steps} samples would take {log_bytes / 1e9:.1f} GB "
            f"(limit {_MAX_LOG_BYTES / 1e9:.0f} GB); pass a larger log_every or a smaller batch"
        )

    x_plant = np.concatenate([poses, np.zeros((batch, 3 + layout.n_wheels))], axis=1)
    init = laws.parametric_initial_state_function(controller)
    if n_ctrl:
        x_ctrl = np.asarray(
            init.map(batch)(
                poses.T,
                np.zeros((3, batch)),
                np.tile(ref[0][:, None], batch),
                np.tile(p_law[:, None], batch),
            )
        ).T.reshape(batch, n_ctrl)
    else:
        x_ctrl = np.zeros((batch, 0))
    x_sense = initial_sensor_state(sensing, poses, layout.n_wheels)
    x0 = np.concatenate([x_plant, x_ctrl, x_sense], axis=1)

    final, y = _stepper(layout).run(x0, inputs, params, log_every=log_every, threads=threads)
    n = layout.n_wheels
    kept = slice(None, None, log_every)
    pose = y[..., 0:3]
    measured = y[..., 9 + n : 12 + n] if n_sense else pose
    return BatchResults(
        controller=controller,
        t=t[kept],
        pose=pose,
        measured_pose=measured,
        reference=ref[kept],
        s=y[..., 3:6],
        u=y[..., 6:9],
        voltage=y[..., 9 : 9 + n],
        final_state=final[:, :n_plant],
        voltage_limit=robot.voltage_limit,
        sensing=sensing.kind,
        steps=steps,
    )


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
