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
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import LogError, ParameterError
from omni_toolbox.identify._plant import COULOMB_START, FRICTION_SPEED
from omni_toolbox.identify.currents import current_group
from omni_toolbox.identify.diagnostics import Diagnostics, diagnose
from omni_toolbox.identify.equation_error import equation_error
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

EXCITATION_THRESHOLD = 1e-3
"""Share of the voltage power below which a body axis counts as not excited."""

_Z95 = 1.959963984540054
_REMEDY = (
    "weigh the robot and pass --fix mass=KG (or fix inertia or armature_resistance), "
    "or log the wheel currents i_1..i_n"
)


def check_excitation(logs: Sequence[Log], robot: RobotParams) -> None:
    """Raise :class:`LogError` when the logs leave a body axis (x, y, theta) unexcited.

    Each axis is driven by its generalised voltage ``B_c u`` (``B_c`` the rows
    ``cos d_i``, ``sin d_i``, ``1`` of eq. (3)); an axis whose share of the
    voltage power is below :data:`EXCITATION_THRESHOLD` cannot be identified.
    """
    angles = np.asarray(robot.wheel_angles)
    b_c = np.vstack([np.cos(angles), np.sin(angles), np.ones_like(angles)])
    voltage = np.vstack([log.voltage for log in logs])
    power = float(np.mean(voltage**2))
    names = ", ".join(log.name for log in logs)
    if power == 0.0:
        raise LogError(f"{names}: every voltage is 0: nothing is excited")
    share = np.mean((voltage @ b_c.T) ** 2, axis=0) / np.sum(b_c**2, axis=1) / power
    if share[2] < EXCITATION_THRESHOLD:
        raise LogError(f"{names}: theta not excited: inertia cannot be identified")
    if share[0] < EXCITATION_THRESHOLD and share[1] < EXCITATION_THRESHOLD:
        raise LogError(
            f"{names}: x and y not excited: mass (the force gain over mass) cannot be identified"
        )
    for log in logs:
        assert log.wheel_angle is not None
        spread = np.ptp(log.wheel_angle, axis=0)
        quantum = 2 * math.pi / (log.counts_per_turn or 1e9)
        if np.any(spread < 10 * quantum) or np.any(spread == 0.0):
            wheel = int(np.argmin(spread)) + 1
            raise LogError(f"{log.name}: wheel {wheel} hardly moves: its motion cannot be fitted")


@dataclass(frozen=True)
class Identification:
    """Everything ``identify`` found; :meth:`to_json` is the ``--json`` object."""

    robot: RobotParams
    physical: Physical
    fit: Fit
    groups: dict[str, dict[str, Any]]
    coulomb_voltage: tuple[tuple[float, float, float], ...]
    coulomb_force: tuple[tuple[float, float, float] | None, ...]
    friction_speed: tuple[float, float, float] | None
    fit_percent: dict[str, float]
    pose_fit_percent: dict[str, float]
    validation_fit_percent: dict[str, float]
    validation: tuple[Fit, ...]
    fixed: dict[str, float]
    assumptions: tuple[str, ...]
    diagnostics: Diagnostics = field(repr=False)
    logs: tuple[Log, ...] = field(repr=False)
    validation_logs: tuple[Log, ...] = field(repr=False)

    @property
    def not_identifiable(self) -> tuple[str, ...]:
        """Parameters the logs (with the fixes) cannot determine."""
        return tuple(
            name
            for name, ok in zip(FIXABLE, self.physical.identifiable, strict=True)
            if not ok and name not in self.fixed
        )

    @property
    def remedy(self) -> str | None:
        """The measurement that would make the missing parameters identifiable."""
        return _REMEDY if self.not_identifiable else None

    def parameters(self) -> dict[str, float]:
        """The physical parameters (the written robot's values; fixed ones as given)."""
        return {name: float(getattr(self.robot, name)) for name in FIXABLE}

    def ci95(self) -> dict[str, list[float] | None]:
        """95 % intervals; ``[v, v]`` for fixed values, None where not identifiable."""
        result: dict[str, list[float] | None] = {}
        for name in FIXABLE:
            if name in self.fixed:
                result[name] = [self.fixed[name], self.fixed[name]]
                continue
            interval = self.physical.ci95(name)
            result[name] = None if interval is None else [interval[0], interval[1]]
        return result

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` object (keys as documented in ``omni-toolbox identify --help``)."""
        friction = []
        for i, (volts, force) in enumerate(
            zip(self.coulomb_voltage, self.coulomb_force, strict=True)
        ):
            friction.append(
                {
                    "wheel": i + 1,
                    "force": None if force is None else force[0],
                    "ci95": None if force is None else [force[1], force[2]],
                    "voltage": volts[0],
                    "voltage_ci95": [volts[1], volts[2]],
                }
            )
        speed = self.friction_speed
        return {
            "parameters": self.parameters(),
            "ci95": self.ci95(),
            "groups": self.groups,
            "coulomb_friction": friction,
            "friction_speed": None
            if speed is None
            else {"value": speed[0], "ci95": [speed[1], speed[2]], "unit": "m/s"},
            "fit_percent": self.fit_percent,
            "pose_fit_percent": self.pose_fit_percent,
            "validation_fit_percent": self.validation_fit_percent,
            "not_identifiable": list(self.not_identifiable),
            "remedy": self.remedy,
            "fixed": self.fixed,
            "assumptions": list(self.assumptions),
            "diagnostics": self.diagnostics.to_json(),
            "ci95_meaning": (
                "95 % confidence intervals of the true values (the residual diagnostics "
                "find the model consistent with the logs)"
                if not self.diagnostics.misfit
                else "the model's statistical 95 % intervals only, NOT 95 % intervals of the "
                "true values: the residual diagnostics say misfit"
            ),
        }


JUMP_FACTOR = 20.0
"""A wheel faster than this times the guess's no-load speed: a wrapped or glitched counter."""


def check_jumps(logs: Sequence[Log], robot: RobotParams) -> None:
    """Raise :class:`LogError` when a wheel angle jumps between two samples.

    The limit is :data:`JUMP_FACTOR` times the no-load wheel speed of the
    ``--robot`` guess, ``voltage_limit / (K_b N)``: a 16-bit counter that wraps
    jumps by 65,536 counts in one sample, thousands of times faster than any
    wheel the drives can turn.
    """
    k_b = float(robot.back_emf_constant or robot.torque_constant) * robot.gear_ratio
    limit = JUMP_FACTOR * robot.voltage_limit / k_b
    for log in logs:
        angle = _angles(log)
        steps = np.abs(np.diff(angle, axis=0)) / np.diff(log.t)[:, None]
        if not np.any(steps > limit):
            continue
        row, wheel = np.unravel_index(int(np.argmax(steps)), steps.shape)
        jump = float(angle[row + 1, wheel] - angle[row, wheel])
        if log.counts_per_turn is not None:
            column = f"count_{wheel + 1}"
            size = f"{jump * log.counts_per_turn / (2 * math.pi):.0f} counts"
        else:
            column, size = f"phi_{wheel + 1}", f"{jump:.6g} rad"
        raise LogError(
            f"{log.name}: {column} jumps by {size} from sample {row + 1} to {row + 2} (a wheel "
            f"speed of {steps[row, wheel]:.3g} rad/s, over {JUMP_FACTOR:g} times the no-load "
            f"speed {limit / JUMP_FACTOR:.3g} rad/s of the --robot guess): a wrapped or "
            "glitched counter; unwrap the counts before identifying"
        )


def check_currents(logs: Sequence[Log], validate: Sequence[Log]) -> None:
    """Raise :class:`LogError` when some estimation logs have currents and others do not."""
    with_currents = [log.name for log in logs if log.current is not None]
    if with_currents and len(with_currents) != len(logs):
        missing = next(log.name for log in logs if log.current is None)
        raise LogError(
            f"{missing}: no current columns i_1..i_n, but {with_currents[0]} has them; "
            "give the currents in every log or in none"
        )


def check_distinct(logs: Sequence[Log], validate: Sequence[Log]) -> None:
    """Raise :class:`LogError` when two logs share a name or hold the same run.

    A log given twice counts its samples twice (the intervals narrow by ``sqrt 2``
    with no new information) and a held-out log equal to an estimation log
    validates nothing; two logs with one name could not be told apart in the report.
    """
    seen: dict[str, str] = {}
    every = [(log, "log") for log in logs] + [(log, "--validate log") for log in validate]
    for index, (log, role) in enumerate(every):
        for other, other_role in every[:index]:
            if (
                log.t.shape == other.t.shape
                and np.array_equal(log.voltage, other.voltage)
                and np.array_equal(log.wheel_angle, other.wheel_angle)  # type: ignore[arg-type]
            ):
                what = (
                    "a held-out log must be another run"
                    if "--validate" in role + other_role
                    else "the same run twice would count its samples twice"
                )
                raise LogError(
                    f"{log.name} ({role}): the same run as {other.name} ({other_role}); {what}"
                )
        if log.name in seen:
            raise LogError(
                f"{log.name}: two logs have this name ({seen[log.name]} and {role}); "
                "give each log its own name"
            )
        seen[log.name] = role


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
    check_distinct(logs, validate)
    check_currents(logs, validate)
    check_jumps([*logs, *validate], robot)
    check_excitation(logs, robot)
    n = robot.n_wheels
    currents = all(log.current is not None for log in logs)
    assume = equal_constants_applies(fixed, currents=currents)
    speed = FRICTION_SPEED if friction_speed is None else friction_speed
    beta, velocities = _start(logs, robot, speed)
    pins = pinned_groups(robot, fixed, assume=assume)
    free = [True] * (COULOMB_START + n)
    for index, value in pins.items():
        beta[index], free[index] = value, False
    free[COULOMB_START - 1] = friction_speed is None
    fit = fit_output_error(logs, robot, beta, velocities, free=free)
    groups, cov = fit.beta[:3].copy(), fit.covariance[:3, :3].copy()
    free_groups = list(free[:3])
    if currents:
        back_emf = math.exp(fit.beta[2])
        value, variance = current_group(logs, robot, back_emf=back_emf)
        # ln(1/R_a) depends on the fitted K_b N/R_w: carry its uncertainty (delta method).
        step = 1e-4
        moved, _ = current_group(logs, robot, back_emf=back_emf * math.exp(step))
        row = np.zeros(len(groups))
        row[2] = (moved - value) / step
        groups = np.append(groups, value)
        cov = np.pad(cov, ((0, 1), (0, 1)))
        cov[-1, :-1] = cov[:-1, -1] = row @ cov[:-1, :-1]
        cov[-1, -1] = variance + float(row @ cov[:-1, :-1] @ row)
        free_groups.append(True)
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
            "definition": definition,
            "estimated": bool(free[g]),
        }
    volts, forces = _friction(fit, physical, identified, free_groups)
    fits = {
        log.name: fit_percent(log.wheel_angle, sim.phi + zero)  # type: ignore[arg-type]
        for log, sim, zero in zip(logs, fit.simulations, fit.zeros, strict=True)
    }
    poses = {
        log.name: _pose_fit(log, sim.pose)
        for log, sim in zip(logs, fit.simulations, strict=True)
        if log.pose is not None
    }
    entries: list[tuple[str, str, Array, Array]] = [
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
    return Identification(
        robot=identified,
        physical=physical,
        fit=fit,
        groups=group_table,
        coulomb_voltage=volts,
        coulomb_force=forces,
        friction_speed=_speed(fit) if friction_speed is None and _has_friction(fit, n) else None,
        fit_percent=fits,
        pose_fit_percent=poses,
        validation_fit_percent=validation,
        validation=tuple(held),
        fixed=fixed,
        assumptions=_assumptions(physical, fixed, currents, logs, robot, friction_speed, fit)
        + (
            (f"input delay {delay} samples (given): u_i reaches the motors {delay} samples late",)
            if delay
            else ()
        ),
        diagnostics=diagnose(entries, fits, validation, quantisers),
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


def _angles(log: Log) -> Array:
    """The logged wheel angles (a log for identify always has them)."""
    assert log.wheel_angle is not None
    return log.wheel_angle


def _has_friction(fit: Fit, n: int) -> bool:
    """Whether some wheel's Coulomb friction is significantly nonzero (beyond its 95 % interval)."""
    for i in range(n):
        k = COULOMB_START + i
        if abs(fit.beta[k]) > _Z95 * math.sqrt(max(float(fit.covariance[k, k]), 0.0)):
            return True
    return False


def _speed(fit: Fit) -> tuple[float, float, float]:
    """The Coulomb model's rim speed (m/s) with its 95 % interval (log-normal)."""
    k = COULOMB_START - 1
    sigma = math.sqrt(max(float(fit.covariance[k, k]), 0.0))
    value = float(fit.beta[k])
    return math.exp(value), math.exp(value - _Z95 * sigma), math.exp(value + _Z95 * sigma)


def _friction(
    fit: Fit, physical: Physical, robot: RobotParams, free_groups: Sequence[bool]
) -> tuple[tuple[tuple[float, float, float], ...], tuple[tuple[float, float, float] | None, ...]]:
    """Coulomb friction per wheel: volts ``e_i`` and, where the mass is known, newtons ``e_i g``."""
    n = robot.n_wheels
    volts = []
    forces: list[tuple[float, float, float] | None] = []
    mass_known = physical.identifiable[FIXABLE.index("mass")]
    # d ln(M_t) / d beta: through the groups the physical solve used.
    d_mass = np.zeros(len(fit.beta))
    d_mass[:3] = physical.sensitivity[FIXABLE.index("mass"), :3]
    for i in range(n):
        k = COULOMB_START + i
        e = float(fit.beta[k])
        sigma = math.sqrt(max(float(fit.covariance[k, k]), 0.0))
        volts.append((e, e - _Z95 * sigma, e + _Z95 * sigma))
        if not mass_known:
            forces.append(None)
            continue
        g = math.exp(fit.beta[0]) * robot.mass  # force gain g = (g/M_t) M_t, N/V
        gradient = e * g * d_mass
        gradient[0] += e * g  # d(e g)/d ln(g/M_t)
        gradient[k] += g
        sigma_f = math.sqrt(max(float(gradient @ fit.covariance @ gradient), 0.0))
        forces.append((e * g, e * g - _Z95 * sigma_f, e * g + _Z95 * sigma_f))
    return tuple(volts), tuple(forces)


def _assumptions(
    physical: Physical,
    fixed: Mapping[str, float],
    currents: bool,
    logs: Sequence[Log],
    robot: RobotParams,
    speed: float | None,
    fit: Fit,
) -> tuple[str, ...]:
    width = "estimated" if speed is None else f"{speed:g} m/s (given)"
    if speed is None and not _has_friction(fit, robot.n_wheels):
        width = "not identifiable (no Coulomb friction found)"
    notes = [
        "geometry exact as in --robot: body_radius, wheel_radius, wheel_angles, gear_ratio, "
        "encoder_ppr; voltage_limit is the drive's clipping",
        f"model: eq. (9) with rim friction -F_i tanh(v_i / speed), speed {width}; "
        "no wheel inertia, inductance or slip",
        "viscous rim friction cannot be told from back-EMF damping without currents: it is "
        "part of back_emf_constant",
        "the logged u_i are the applied voltages, clipped at voltage_limit by the model",
        "output-error fit on the wheel angles; per log the initial body velocity and encoder "
        "zeros are estimated; covariance: sandwich (J^T J)^-1 Omega (J^T J)^-1 with Omega the "
        f"Bartlett long-run covariance of the scores over {fit.lag} samples",
    ]
    if physical.assumed_equal_constants:
        notes.append("back_emf_constant = torque_constant (ideal DC motor, SI units)")
    if not currents:
        notes.append("no currents logged: K_t and R_a follow only through a fixed value")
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
