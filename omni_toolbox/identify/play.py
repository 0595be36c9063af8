"""Open-loop play: a voltage profile on the simulated robot, logged in the identification format.

So anyone can try identification without a robot (and the tests use it): the
profile drives the true plant of eq. (9) open loop (ZOH voltages clipped at
the robot's limit, loads and rim friction from :mod:`omni_toolbox.disturbances`),
and the wheel angles are read as the simulator reads them: exact (``"ideal"``),
or by the encoder model of :mod:`omni_toolbox.sensing` (``"encoder"``: x4
counts, ``4 encoder_ppr`` per turn). ``seed`` draws each encoder's zero within
one count (where in its first count a wheel sits at power-on), so two seeds
give two quantisations of the same motion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt

from omni_toolbox import model
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.identify._plant import Disturbance, encoder_counts, simulate_open_loop
from omni_toolbox.identify.logs import Log
from omni_toolbox.params import RobotParams

__all__ = ["CURRENT_NOISE", "play"]

CURRENT_NOISE = 0.01
"""Default rms noise of a played current sensor, A (a Hall-effect sensor's)."""

Array = npt.NDArray[np.float64]


def play(
    t: Array,
    voltage: Array,
    *,
    robot: RobotParams,
    sensing: Literal["ideal", "encoder"] = "encoder",
    disturbances: Sequence[Disturbance] = (),
    seed: int = 0,
    with_pose: bool = False,
    with_currents: bool = False,
    current_noise: float = CURRENT_NOISE,
    name: str = "play",
) -> tuple[Log, npt.NDArray[np.int64] | None]:
    """Play ``voltage`` on the true ``robot``; return the log and, with encoders, the counts.

    Parameters
    ----------
    t : ndarray, shape (N,)
        s, uniform.
    voltage : ndarray, shape (N, n)
        V; ``voltage[k]`` is held over ``[t_k, t_{k+1})``.
    robot : RobotParams
        The true plant (its wheel count must match ``voltage``).
    sensing : {"ideal", "encoder"}
    disturbances : sequence of Disturbance
        World loads and ``WheelFriction`` (Coulomb friction included).
    seed : int
        Encoder zeros (module docstring).
    with_pose : bool
        Also log the true pose ``x, y, theta`` (as motion capture would).
    with_currents : bool
        Also log the wheel currents ``i = (u - K_b N omega) / R_a`` (eq. (6)).
    current_noise : float
        Rms of the current sensor's white Gaussian noise, A (drawn from ``seed``);
        0 for exact currents. The residual tests of ``identify`` assume a sensor's
        noise: exact currents leave only the fit's own error, which is not white.
    name : str
        The log's name.

    Returns
    -------
    (Log, counts)
        ``counts`` is ``(N, n)`` whole numbers with encoder sensing, else None;
        the log's wheel angles are then ``counts * 2 pi / (4 encoder_ppr)``.
    """
    if voltage.ndim != 2 or voltage.shape[1] != robot.n_wheels:
        raise ParameterError(
            f"the profile has {voltage.shape[-1]} wheel voltages, the plant robot has "
            f"{robot.n_wheels} wheels"
        )
    if not (math.isfinite(current_noise) and current_noise >= 0.0):
        raise ParameterError(
            f"--current-noise {current_noise!r}: expected a finite number >= 0 (A rms)"
        )
    if sensing not in ("ideal", "encoder"):
        raise ParameterError(f"--sensing must be ideal or encoder, got {sensing!r}")
    states = simulate_open_loop(robot, t, voltage, disturbances=disturbances)
    angle = states[:, 6:]
    counts = None
    if sensing == "encoder":
        quantum = 2.0 * math.pi / robot.counts_per_wheel_turn
        zero = np.random.default_rng(seed).uniform(0.0, quantum, robot.n_wheels)
        counts = encoder_counts(robot, angle + zero)
        angle = counts.astype(float) * quantum
    current = None
    if with_currents:
        speed = model.wheel_speeds(robot, states[:, 2], states[:, 3:6])  # wheel rad/s
        applied = np.clip(voltage, -robot.voltage_limit, robot.voltage_limit)
        back_emf = float(robot.back_emf_constant) * robot.gear_ratio * speed  # type: ignore[arg-type]
        current = (applied - back_emf) / robot.armature_resistance
        if current_noise:
            rng = np.random.default_rng([seed, 1])
            current = current + rng.normal(0.0, current_noise, current.shape)
    log = Log(
        name=name,
        t=np.asarray(t, dtype=float),
        voltage=np.clip(voltage, -robot.voltage_limit, robot.voltage_limit),
        wheel_angle=angle,
        counts_per_turn=robot.counts_per_wheel_turn if counts is not None else None,
        pose=states[:, 0:3] if with_pose else None,
        current=current,
    )
    return log, counts
