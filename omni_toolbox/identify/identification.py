"""``identify``: from logged runs to a robot, its confidence intervals and an uncertainty box.

The steps (each in its own module):

1. check that the logs excite every body axis (:func:`check_excitation`);
2. equation-error start (:mod:`.equation_error`);
3. output-error fit of the groups, the Coulomb friction of each wheel and each
   log's initial velocity and encoder zeros (:mod:`.output_error`);
4. the physical parameters and what the logs cannot determine (:mod:`.physical`);
5. the fit % on each estimation log and, with the parameters held, on each
   validation log (only its initial conditions are fitted).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import LogError, ParameterError
from omni_toolbox.identify._plant import COULOMB_START, FRICTION_SPEED
from omni_toolbox.identify.checks import (
    EXCITATION_THRESHOLD,
    _angles,
    check_currents,
    check_distinct,
    check_excitation,
    check_jumps,
    check_voltages,
)
from omni_toolbox.identify.currents import fit_currents
from omni_toolbox.identify.diagnostics import diagnose
from omni_toolbox.identify.equation_error import equation_error
from omni_toolbox.identify.friction import (
    coulomb_friction,
    friction_speed_interval,
    groups_with_currents,
    has_friction,
    viscous_friction,
)
from omni_toolbox.identify.logs import Log
from omni_toolbox.identify.output_error import Fit, fit_output_error, fit_percent
from omni_toolbox.identify.physical import (
    FIXABLE,
    GROUPS,
    Physical,
    check_fixes,
    equal_constants_applies,
    pinned_groups,
    solve_physical,
)
from omni_toolbox.identify.result import Identification
from omni_toolbox.params import RobotParams

__all__ = [
    "EXCITATION_THRESHOLD",
    "Identification",
    "check_currents",
    "check_distinct",
    "check_excitation",
    "check_jumps",
    "identify",
]

Array = npt.NDArray[np.float64]

FRICTION_MODELS = ("coulomb", "viscous")
"""``--friction``: rim friction Coulomb only, or viscous too (with logged currents)."""

_Z95 = 1.959963984540054


def _start(logs: Sequence[Log], robot: RobotParams, speed: float) -> tuple[Array, list[Array]]:
    """The model vector and initial velocities to start from (the equation error, or the
    ``--robot`` guess where it gives a non-positive group)."""
    initial = equation_error(logs, robot, speed=speed)
    if initial.valid:
        groups = [initial.force_over_mass, initial.force_over_inertia, initial.back_emf]
        coulomb = np.clip(initial.coulomb, 0.0, None)
    else:
        g = robot.force_gain
        groups = [g / robot.mass, g * robot.body_radius / robot.inertia, robot.damping_gain / g]
        coulomb = np.zeros(robot.n_wheels)
    return np.concatenate([np.log(groups), [math.log(speed)], coulomb]), list(
        initial.initial_velocity
    )


def _pose_fit(log: Log, simulated: Array) -> float:
    """Fit % of the simulated pose (from the logged initial pose) against the logged one.

    The logged heading is unwrapped first: motion capture often reports it in (-pi, pi].
    """
    assert log.pose is not None
    logged = log.pose.copy()
    logged[:, 2] = np.unwrap(logged[:, 2])
    start = logged[0]
    c, s = math.cos(start[2]), math.sin(start[2])
    world = np.column_stack(
        [
            start[0] + c * simulated[:, 0] - s * simulated[:, 1],
            start[1] + s * simulated[:, 0] + c * simulated[:, 1],
            start[2] + simulated[:, 2],
        ]
    )
    return fit_percent(logged, world)


def identify(
    logs: Sequence[Log],
    *,
    robot: RobotParams,
    fix: Mapping[str, float] | None = None,
    validate: Sequence[Log] = (),
    friction_speed: float | None = None,
    delay: int = 0,
    friction: str = "coulomb",
) -> Identification:
    """Identify the robot from logged runs (module docstring).

    Parameters
    ----------
    logs : sequence of Log
        Estimation logs (with wheel angles), fitted together.
    robot : RobotParams
        Geometry (exact: ``body_radius``, ``wheel_radius``, ``wheel_angles``,
        ``gear_ratio``, ``encoder_ppr``, ``voltage_limit``) and starting guesses.
    fix : mapping, optional
        Known values of some of :data:`FIXABLE` (SI).
    validate : sequence of Log
        Held-out logs: only their initial conditions are fitted.
    friction_speed : float, optional
        Rim speed of the smooth Coulomb model ``tanh(v/speed)``, m/s, if known;
        by default it is estimated (starting from the simulator's 0.01 m/s).
    delay : int
        Known input delay, samples: the voltage logged at sample ``k`` reaches
        the motors at ``k + delay`` (a drive that applies the command one
        control period late, say). The logs' voltages are shifted by it (zeros
        before the first) before anything is fitted; the residual diagnostics
        show whether a delay is left.
    friction : {"coulomb", "viscous"}
        ``"viscous"`` adds viscous rim friction ``c v`` (equal on every wheel),
        told from the back-EMF by the logged currents (:mod:`.currents`): it
        needs currents in every log.
    """
    if not logs:
        raise LogError("identify needs at least one log")
    shortest = min(log.n_samples for log in [*logs, *validate])
    if isinstance(delay, bool) or not isinstance(delay, int) or not 0 <= delay < shortest // 10:
        raise ParameterError(
            f"--delay {delay!r}: expected a whole number of samples from 0 to "
            f"{shortest // 10 - 1} (a tenth of the shortest log)"
        )
    if delay:
        logs, validate = _delayed(logs, delay), _delayed(validate, delay)
    fixed = check_fixes(dict(fix or {}))
    if friction_speed is not None and not (math.isfinite(friction_speed) and friction_speed > 0):
        raise ParameterError(
            f"--friction-speed must be a finite number > 0 m/s, got {friction_speed!r}"
        )
    if friction not in FRICTION_MODELS:
        raise ParameterError(
            f"--friction {friction!r}: expected one of {', '.join(FRICTION_MODELS)}"
        )
    viscous = friction == "viscous"
    check_distinct(logs, validate)
    check_currents(logs, validate)
    if viscous and any(log.current is None for log in logs):
        raise ParameterError(
            "--friction viscous needs the wheel currents i_1..i_n in every log: without "
            "them viscous rim friction cannot be told from the back-EMF"
        )
    check_voltages([*logs, *validate], robot)
    check_jumps([*logs, *validate], robot)
    check_excitation(logs, robot)
    n = robot.n_wheels
    currents = all(log.current is not None for log in logs)
    assume = equal_constants_applies(fixed, currents=currents)
    speed = FRICTION_SPEED if friction_speed is None else friction_speed
    beta, velocities = _start(logs, robot, speed)
    pins = pinned_groups(robot, fixed, assume=assume)
    free = [True] * (COULOMB_START + n)
    if viscous:  # the motion's damping is then the back-EMF plus c/g: never pinned by K_b
        pins.pop(2, None)
    for index, value in pins.items():
        beta[index], free[index] = value, False
    free[COULOMB_START - 1] = friction_speed is None
    fit = fit_output_error(logs, robot, beta, velocities, free=free)
    groups, cov = fit.beta[:3].copy(), fit.covariance[:3, :3].copy()
    free_groups = list(free[:3])
    currents_fit = fit_currents(logs, robot, fit, viscous=viscous) if currents else None
    if currents_fit is not None:
        groups, cov, free_groups = groups_with_currents(fit, currents_fit, free_groups)
    physical = solve_physical(robot, groups, cov, fixes=fixed, currents=currents, free=free_groups)
    values = {name: float(np.exp(z)) for name, z in zip(FIXABLE, physical.log_value, strict=True)}
    values.update(fixed)
    identified = RobotParams(
        mass=values["mass"],
        inertia=values["inertia"],
        body_radius=robot.body_radius,
        wheel_radius=robot.wheel_radius,
        torque_constant=values["torque_constant"],
        armature_resistance=values["armature_resistance"],
        gear_ratio=robot.gear_ratio,
        back_emf_constant=values["back_emf_constant"],
        wheel_angles=robot.wheel_angles,
        voltage_limit=robot.voltage_limit,
        encoder_ppr=robot.encoder_ppr,
    )
    group_table: dict[str, dict[str, Any]] = {}
    for g, (name, unit, definition) in enumerate(GROUPS):
        sigma = math.sqrt(max(float(fit.covariance[g, g]), 0.0))
        group_table[name] = {
            "value": float(np.exp(fit.beta[g])),
            "ci95": [
                float(np.exp(fit.beta[g] - _Z95 * sigma)),
                float(np.exp(fit.beta[g] + _Z95 * sigma)),
            ],
            "unit": unit,
            "definition": definition + (" + c/g (viscous)" if viscous and g == 2 else ""),
            "estimated": bool(free[g]),
        }
    volts, forces = coulomb_friction(fit, physical, identified, free_groups)
    fits = {
        log.name: fit_percent(log.wheel_angle, sim.phi + zero)  # type: ignore[arg-type]
        for log, sim, zero in zip(logs, fit.simulations, fit.zeros, strict=True)
    }
    poses = {
        log.name: _pose_fit(log, sim.pose)
        for log, sim in zip(logs, fit.simulations, strict=True)
        if log.pose is not None
    }
    entries: list[tuple[str, str, Array, Array] | tuple[str, str, Array, Array, str]] = [
        (log.name, "estimation", sim.phi + zero - _angles(log), log.voltage)
        for log, sim, zero in zip(logs, fit.simulations, fit.zeros, strict=True)
    ]
    quantisers = [
        _quantiser(log, sim.phi + zero)
        for log, sim, zero in zip(logs, fit.simulations, fit.zeros, strict=True)
    ]
    held: list[Fit] = []
    validation = {}
    for log in validate:
        start = _start([log], robot, speed)[1]
        one = fit_output_error([log], robot, fit.beta, start, free=[False] * len(fit.beta))
        held.append(one)
        simulated = one.simulations[0].phi + one.zeros[0]
        validation[log.name] = fit_percent(log.wheel_angle, simulated)  # type: ignore[arg-type]
        entries.append((log.name, "validation", simulated - _angles(log), log.voltage))
        quantisers.append(_quantiser(log, simulated))
        if log.pose is not None:
            poses[log.name] = _pose_fit(log, one.simulations[0].pose)
    viscous_found = None
    if currents_fit is not None:
        entries += [
            (log.name, "estimation", residual, log.voltage, "current")
            for log, residual in zip(logs, currents_fit.residuals, strict=True)
        ]
        quantisers += [None] * len(logs)
        for log, one in zip(validate, held, strict=True):
            if log.current is not None:
                residual = currents_fit.residual(log, robot, one.simulations[0])
                entries.append((log.name, "validation", residual, log.voltage, "current"))
                quantisers.append(None)
        if viscous:
            viscous_found = viscous_friction(fit, currents_fit, physical, groups, cov)
    return Identification(
        robot=identified,
        physical=physical,
        fit=fit,
        groups=group_table,
        coulomb_voltage=volts,
        coulomb_force=forces,
        friction_speed=friction_speed_interval(fit)
        if friction_speed is None and has_friction(fit, n)
        else None,
        fit_percent=fits,
        pose_fit_percent=poses,
        validation_fit_percent=validation,
        validation=tuple(held),
        fixed=fixed,
        assumptions=_assumptions(
            physical, fixed, currents, logs, robot, friction_speed, fit, viscous=viscous
        )
        + (
            (f"input delay {delay} samples (given): u_i reaches the motors {delay} samples late",)
            if delay
            else ()
        ),
        diagnostics=diagnose(entries, fits, validation, quantisers),
        viscous_friction=viscous_found,
        logs=tuple(logs),
        validation_logs=tuple(validate),
    )


def _quantiser(log: Log, simulated: Array) -> tuple[Array, float] | None:
    """The fitted angles and the count (rad) of a log of counts, for the diagnostics' null.

    The fitted zero ``o`` absorbs the mean quantisation error ``q/2`` of the floor
    quantiser (see :mod:`.output_error`): the angle it quantises is ``phi + o - q/2``.
    """
    if log.counts_per_turn is None:
        return None
    quantum = 2.0 * math.pi / log.counts_per_turn
    return simulated - 0.5 * quantum, quantum


def _delayed(logs: Sequence[Log], delay: int) -> list[Log]:
    """The logs with each voltage applied ``delay`` samples later (zeros before the first)."""
    result = []
    for log in logs:
        shifted = np.vstack([np.zeros((delay, log.n_wheels)), log.voltage[:-delay]])
        result.append(dataclasses.replace(log, voltage=shifted))
    return result


def _assumptions(
    physical: Physical,
    fixed: Mapping[str, float],
    currents: bool,
    logs: Sequence[Log],
    robot: RobotParams,
    speed: float | None,
    fit: Fit,
    *,
    viscous: bool = False,
) -> tuple[str, ...]:
    width = "estimated" if speed is None else f"{speed:g} m/s (given)"
    if speed is None and not has_friction(fit, robot.n_wheels):
        width = "not identifiable (no Coulomb friction found)"
    notes = [
        "geometry exact as in --robot: body_radius, wheel_radius, wheel_angles, gear_ratio, "
        "encoder_ppr; voltage_limit is the drive's clipping",
        f"model: eq. (9) with rim friction -F_i tanh(v_i / speed), speed {width}; "
        "no wheel inertia, inductance or slip",
        "viscous rim friction c v (equal on every wheel) estimated: the currents give the "
        "back-EMF, the motion's damping the rest (--friction viscous)"
        if viscous
        else "viscous rim friction cannot be told from back-EMF damping without currents "
        "(with currents: --friction viscous): it is part of back_emf_constant",
        "the logged u_i are the applied voltages, clipped at voltage_limit by the model",
        "output-error fit on the wheel angles; per log the initial body velocity and encoder "
        "zeros are estimated; covariance: sandwich (J^T J)^-1 Omega (J^T J)^-1 with Omega the "
        f"Bartlett long-run covariance of the scores over {fit.lag} samples",
    ]
    if physical.assumed_equal_constants:
        notes.append("back_emf_constant = torque_constant (ideal DC motor, SI units)")
    if not currents:
        notes.append("no currents logged: K_t and R_a follow only through a fixed value")
    else:
        notes.append(
            "currents: i = (u - K_b N omega) / R_a with the fitted wheel speeds, regressed on "
            "the unsaturated samples; the residuals tested as the wheel angles' are"
        )
    saturated = sum(int(np.sum(np.abs(log.voltage) >= 0.999 * robot.voltage_limit)) for log in logs)
    if saturated:
        notes.append(
            f"{saturated} samples at the voltage limit: left out of the equation-error start"
        )
    if physical.overdetermined:
        notes.append(
            "the fixed values over-determine the groups: the parameters are their "
            "weighted least-squares compromise"
        )
    for name, value in fixed.items():
        notes.append(f"{name} fixed at {value:g}")
    return tuple(notes)
