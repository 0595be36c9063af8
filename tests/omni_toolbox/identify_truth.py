"""An independent simulator of a real robot that is *not* its identification model.

Written from the physics (``../shared/paper/equations.md``, eqs. (1)-(8)), in NumPy,
sharing no code with :mod:`omni_toolbox.identify` (not its CasADi plant, RK4, encoder
or ``play``), so that the identification tests check the tool against an oracle:

* rigid body in the world frame, eq. (1), driven by the rim forces of eqs. (2)-(4);
* per wheel a DC motor with optional armature inductance ``L_a`` (the model has
  none), a torque constant that may differ per wheel (unequal motors), viscous rim
  friction ``c v`` and Coulomb friction ``F tanh(v / speed)``;
* the voltage command at the control rate, held (ZOH), applied ``delay`` control
  samples late, clipped at the drive's limit;
* encoders: floor quantisation of ``phi + zero`` with a random zero per wheel, read
  at the control rate; the log keeps every ``decimate``-th control sample.

RK4 with ``substeps`` steps per control sample, batched over experiments
(:func:`simulate_many`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Truth:
    """The hidden robot (SI). ``torque_scale`` multiplies ``K_t`` and ``K_b`` per wheel."""

    mass: float = 3.5
    inertia: float = 0.03
    body_radius: float = 0.12
    wheel_radius: float = 0.024
    torque_constant: float = 0.018
    back_emf_constant: float = 0.018
    armature_resistance: float = 3.2
    gear_ratio: float = 19.0
    voltage_limit: float = 12.0
    counts_per_turn: int = 2000
    inductance: float = 0.0
    viscous: float = 0.0
    coulomb: float = 0.3
    friction_speed: float = 0.01
    torque_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    wheel_angles: tuple[float, float, float] = field(
        default=(0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
    )


@dataclass(frozen=True)
class Run:
    """One logged run: what a CSV log would hold, and the truth's currents."""

    t: Array
    voltage: Array
    counts: npt.NDArray[np.int64]
    current: Array


@dataclass(frozen=True)
class Case:
    """One experiment of :func:`simulate_many`: the hidden robot, its command and its log."""

    truth: Truth
    voltage: Array
    delay: int = 0
    decimate: int = 1
    seed: int = 0


def simulate(
    truth: Truth,
    voltage: Array,
    control_time: float,
    *,
    delay: int = 0,
    decimate: int = 1,
    substeps: int = 2,
    seed: int = 0,
) -> Run:
    """Drive the hidden robot with ``voltage`` ``(N, 3)`` commanded every ``control_time`` s."""
    case = Case(truth, voltage, delay=delay, decimate=decimate, seed=seed)
    return simulate_many([case], control_time, substeps=substeps)[0]


def simulate_many(cases: list[Case], control_time: float, *, substeps: int = 2) -> list[Run]:
    """Every case at once (one batched RK4 over the experiments; commands of equal length)."""
    batch = len(cases)
    steps = len(cases[0].voltage)
    n = len(cases[0].truth.wheel_angles)

    def column(name: str) -> Array:
        return np.array([float(getattr(case.truth, name)) for case in cases])[:, None]

    angles = np.array([case.truth.wheel_angles for case in cases])
    scale = np.array([case.truth.torque_scale for case in cases])
    k_t = column("torque_constant") * column("gear_ratio") * scale  # at the wheel, N m/A
    k_b = column("back_emf_constant") * column("gear_ratio") * scale  # V s/rad at the wheel
    arm, r_w = column("body_radius"), column("wheel_radius")
    r_a, inductance = column("armature_resistance"), column("inductance")
    viscous, coulomb, speed = column("viscous"), column("coulomb"), column("friction_speed")
    mass, inertia, limit = column("mass")[:, 0], column("inertia")[:, 0], column("voltage_limit")
    has_l = inductance[:, 0] > 0.0
    safe_l = np.where(inductance > 0.0, inductance, 1.0)
    applied = np.zeros((batch, steps, n))
    for b, case in enumerate(cases):
        if len(case.voltage) != steps:
            raise ValueError("simulate_many: every command must have the same length")
        delayed = np.vstack([np.zeros((case.delay, n)), case.voltage])[:steps]
        applied[b] = np.clip(delayed, -limit[b], limit[b])

    def rim_speed(x: Array) -> tuple[Array, Array]:
        heading = x[:, 2:3] + angles
        rim = np.cos(heading) * x[:, 3:4] + np.sin(heading) * x[:, 4:5] + arm * x[:, 5:6]
        return heading, rim

    def algebraic_current(x: Array, u: Array) -> Array:
        _, rim = rim_speed(x)
        return (u - k_b * rim / r_w) / r_a

    def derivative(x: Array, u: Array) -> Array:
        heading, rim = rim_speed(x)
        omega = rim / r_w
        state_current = x[:, 6 + n :]
        current = np.where(has_l[:, None], state_current, (u - k_b * omega) / r_a)
        di = np.where(has_l[:, None], (u - r_a * state_current - k_b * omega) / safe_l, 0.0)
        force = k_t * current / r_w - viscous * rim - coulomb * np.tanh(rim / speed)
        accel = np.column_stack(
            [
                np.sum(force * np.cos(heading), axis=1) / mass,
                np.sum(force * np.sin(heading), axis=1) / mass,
                arm[:, 0] * np.sum(force, axis=1) / inertia,
            ]
        )
        return np.concatenate([x[:, 3:6], accel, omega, di], axis=1)

    x = np.zeros((batch, 6 + 2 * n))  # the current states stay 0 where L_a = 0
    h = control_time / substeps
    phi = np.zeros((batch, steps, n))
    currents = np.zeros((batch, steps, n))
    for k in range(steps):
        phi[:, k] = x[:, 6 : 6 + n]
        u = applied[:, k]
        currents[:, k] = np.where(has_l[:, None], x[:, 6 + n :], algebraic_current(x, u))
        for _ in range(substeps):
            k1 = derivative(x, u)
            k2 = derivative(x + 0.5 * h * k1, u)
            k3 = derivative(x + 0.5 * h * k2, u)
            k4 = derivative(x + h * k3, u)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    t = np.arange(steps, dtype=float) * control_time
    runs = []
    for b, case in enumerate(cases):
        rng = np.random.default_rng(case.seed)
        quantum = 2.0 * math.pi / case.truth.counts_per_turn
        zero = rng.uniform(0.0, quantum, n)
        counts = np.floor((phi[b] + zero) / quantum).astype(np.int64)
        keep = slice(None, None, case.decimate)
        runs.append(Run(t[keep], case.voltage[keep], counts[keep], currents[b, keep]))
    return runs
