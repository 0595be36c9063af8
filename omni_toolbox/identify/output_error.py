"""The output-error fit: simulate the logged voltages through eq. (9), match the wheel angles.

Parameters ``theta`` of the fit:

* the model vector ``beta = [ln(g/M_t), ln(g L/I_z), ln(K_b N/R_w), ln(speed),
  e_1..e_n]`` shared by every log (the entries the caller pins are left out);
  ``e_i`` is wheel ``i``'s Coulomb friction in volts and ``speed`` the rim speed
  of its smooth model ``tanh(v / speed)``;
* per log, the unknown initial body velocity ``v_0`` (3) and the zero of each
  wheel angle ``o_i`` (the encoders' zero is arbitrary; it also absorbs the
  mean quantisation error ``q/2`` of a floor quantiser).

Residuals: ``phi_sim(theta) + o - phi_measured`` at every sample of every wheel
and log, in rad, equally weighted. The model and its Jacobian are one compiled
pass per log (:func:`omni_toolbox.identify._plant.sensitivity_stepper`: RK4 of
eq. (9) with forward sensitivities, CasADi generated C); the logs of one
evaluation run together on the available cores. The minimiser is scipy's
``least_squares`` (Levenberg-Marquardt, MINPACK, scaled by the Jacobian: a QR of
the tall Jacobian per step, where the trust-region methods would take an SVD).

Covariance (:func:`covariance`): the sandwich ``(J^T J)^{-1} Omega (J^T J)^{-1}``
with ``Omega`` the Bartlett (Newey-West) long-run covariance of the per-sample
scores ``s_k = J_k^T r_k``, over a lag that covers the residuals'
autocorrelation. For white residuals it reduces to the textbook
``sigma^2 (J^T J)^{-1}``, ``sigma^2 = r^T r / (m - p)``; quantisation at low
wheel speeds and any model error make the residuals coloured, and the
textbook form is then overconfident.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from omni_toolbox.exceptions import LogError
from omni_toolbox.identify._plant import COULOMB_START, N_INITIAL, sensitivity_stepper
from omni_toolbox.identify.logs import Log
from omni_toolbox.params import RobotParams

__all__ = ["Fit", "Simulation", "covariance", "fit_output_error", "fit_percent", "simulate_logs"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Simulation:
    """The model's response to one log: ``pose (N, 3)`` from a zero pose, ``phi (N, n)``
    (without the zeros ``o``), ``dphi/dtheta_log`` ``(N, n, 3 + 4 + n)`` over
    ``[v_0, beta]`` and the wheel speeds ``phi' (N, n)``, rad/s, at each sample."""

    pose: Array
    phi: Array
    sensitivity: Array
    wheel_speed: Array


@dataclass(frozen=True)
class Fit:
    """The result of :func:`fit_output_error`.

    ``beta`` the full model vector (pinned entries as given), ``free`` which
    entries were estimated, ``covariance`` of ``beta`` (zero rows and columns
    for pinned entries), ``initial_velocity`` and ``zeros`` per log,
    ``simulations`` per log at the optimum, ``residual_rms`` (rad),
    ``white_covariance`` the textbook ``sigma^2 (J^T J)^{-1}`` for comparison,
    ``lag`` the Bartlett lag (samples), ``evaluations`` of the model.
    """

    beta: Array
    free: tuple[bool, ...]
    covariance: Array
    white_covariance: Array
    initial_velocity: tuple[Array, ...]
    zeros: tuple[Array, ...]
    simulations: tuple[Simulation, ...]
    residual_rms: float
    lag: int
    evaluations: int


def simulate_logs(
    logs: Sequence[Log],
    robot: RobotParams,
    beta: Array,
    initial_velocity: Sequence[Array],
) -> list[Simulation]:
    """Simulate every log's voltages through the model (``_plant.sensitivity_stepper``)."""
    n = robot.n_wheels
    n_state, n_theta = 6 + n, N_INITIAL + COULOMB_START + n
    stepper = sensitivity_stepper(robot.wheel_angles)
    longest = max(log.n_samples for log in logs)
    inputs = np.zeros((len(logs), longest, n))
    x0 = np.zeros((len(logs), n_state * (1 + n_theta)))
    params = np.zeros((len(logs), len(beta) + 4))
    start = np.zeros((n_state, n_theta))
    start[3:6, 0:3] = np.eye(3)  # the initial velocity is theta's first block
    for b, (log, velocity) in enumerate(zip(logs, initial_velocity, strict=True)):
        inputs[b, : log.n_samples] = log.voltage
        x0[b, 3:6] = velocity
        x0[b, n_state:] = start.ravel(order="F")
        constants = [robot.body_radius, robot.wheel_radius, robot.voltage_limit]
        params[b] = np.concatenate([beta, constants, [log.sample_time]])
    _, y = stepper.run(x0, inputs, params, threads=min(len(logs), os.cpu_count() or 1))
    result = []
    for b, log in enumerate(logs):
        rows = y[b, : log.n_samples]
        sens = rows[:, 3 + 2 * n :].reshape(log.n_samples, n_theta, n).transpose(0, 2, 1)
        result.append(
            Simulation(
                pose=rows[:, 0:3],
                phi=rows[:, 3 : 3 + n],
                sensitivity=sens,
                wheel_speed=rows[:, 3 + n : 3 + 2 * n],
            )
        )
    return result


def fit_percent(measured: Array, simulated: Array) -> float:
    """NRMSE fit ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)``, percent; columns are signals."""
    spread = np.linalg.norm(measured - measured.mean(axis=0))
    if spread == 0.0:
        return math.nan
    return float(100.0 * (1.0 - np.linalg.norm(measured - simulated) / spread))


def _bartlett(scores: Sequence[Array], lag: int) -> Array:
    """``sum_j (1 - |j|/(lag+1)) Gamma_j`` of the scores, from overlapping window sums."""
    size = scores[0].shape[1]
    omega = np.zeros((size, size))
    for s in scores:
        count = s.shape[0]
        width = min(lag + 1, count)
        total = np.vstack([np.zeros((1, size)), np.cumsum(s, axis=0)])
        windows = total[width:] - total[:-width]
        # Each window sum has covariance sum_|j|<width (width - |j|) Gamma_j (per sample).
        omega += (windows.T @ windows) * (count / (windows.shape[0] * width))
    return omega


def _lag(residuals: Sequence[Array]) -> int:
    """Twice the lag at which the residuals' autocorrelation first falls below 0.1, at least
    the Newey-West rule ``4 (N/100)^(2/9)``, at most a twentieth of the shortest log."""
    shortest = min(r.shape[0] for r in residuals)
    cap = max(1, shortest // 20)
    lag = 1
    for r in residuals:
        centred = r - r.mean(axis=0)
        spectrum = np.fft.rfft(centred, n=2 * r.shape[0], axis=0)
        auto = np.fft.irfft(np.abs(spectrum) ** 2, axis=0)[: r.shape[0]].sum(axis=1)
        auto = auto / auto[0] if auto[0] > 0 else auto
        below = np.nonzero(auto < 0.1)[0]
        lag = max(lag, int(below[0]) if below.size else cap)
    rule = int(4 * (shortest / 100.0) ** (2.0 / 9.0))
    return int(min(cap, max(2 * lag, rule)))


def covariance(
    jacobians: Sequence[Array], residuals: Sequence[Array], n_params: int
) -> tuple[Array, Array, int]:
    """Sandwich (HAC) and textbook covariance of the fit (module docstring), and the lag.

    ``jacobians[l]`` is ``(N_l, n, p)`` and ``residuals[l]`` ``(N_l, n)`` for log ``l``.
    """
    information = sum(np.einsum("kip,kiq->pq", j, j) for j in jacobians)
    inverse = np.linalg.pinv(information)
    m = sum(r.size for r in residuals)
    sigma2 = sum(float(np.sum(r**2)) for r in residuals) / max(m - n_params, 1)
    scores = [np.einsum("kip,ki->kp", j, r) for j, r in zip(jacobians, residuals, strict=True)]
    lag = _lag(residuals)
    omega = _bartlett(scores, lag)
    return inverse @ omega @ inverse, sigma2 * inverse, lag


def fit_output_error(
    logs: Sequence[Log],
    robot: RobotParams,
    beta: Array,
    initial_velocity: Sequence[Array],
    *,
    free: Sequence[bool],
    max_evaluations: int = 60,
) -> Fit:
    """Output-error least squares over every log at once (module docstring).

    Parameters
    ----------
    logs : sequence of Log
        With wheel angles.
    robot : RobotParams
        Geometry (``L``, ``R_w``, wheel angles) and the voltage limit.
    beta : ndarray, shape (4 + n,)
        Starting (and, where ``free`` is False, pinned) model vector.
    initial_velocity : sequence of ndarray, shape (3,)
        Starting body velocity of each log.
    free : sequence of bool, length 4 + n
        Which entries of ``beta`` to estimate; all False fits only the initial conditions.
    """
    n = robot.n_wheels
    n_beta = len(beta)
    mask = np.asarray(free, dtype=bool)
    per_log = N_INITIAL + n
    n_free = int(mask.sum())
    measured = [np.asarray(log.wheel_angle) for log in logs]

    def unpack(theta: Array) -> tuple[Array, list[Array], list[Array]]:
        full = np.array(beta, dtype=float)
        full[mask] = theta[:n_free]
        rest = theta[n_free:].reshape(len(logs), per_log)
        return full, [row[:N_INITIAL] for row in rest], [row[N_INITIAL:] for row in rest]

    cache: dict[bytes, tuple[Array, Array, list[Simulation]]] = {}

    def evaluate(theta: Array) -> tuple[Array, Array, list[Simulation]]:
        key = theta.tobytes()
        if key not in cache:
            cache.clear()
            full, velocities, zeros = unpack(theta)
            sims = simulate_logs(logs, robot, full, velocities)
            residual = np.concatenate(
                [(s.phi + o - y).ravel() for s, o, y in zip(sims, zeros, measured, strict=True)]
            )
            blocks = []
            for index, sim in enumerate(sims):
                count = sim.phi.shape[0]
                block = np.zeros((count, n, n_free + len(logs) * per_log))
                block[:, :, :n_free] = sim.sensitivity[:, :, N_INITIAL:][:, :, mask]
                column = n_free + index * per_log
                block[:, :, column : column + N_INITIAL] = sim.sensitivity[:, :, :N_INITIAL]
                block[:, :, column + N_INITIAL : column + per_log] = np.eye(n)
                blocks.append(block.reshape(count * n, -1))
            cache[key] = (residual, np.vstack(blocks), sims)
        return cache[key]

    zeros0 = []
    for log, y in zip(logs, measured, strict=True):
        half_count = 0.0 if log.counts_per_turn is None else math.pi / log.counts_per_turn
        zeros0.append(y[0] + half_count)
    theta0 = np.concatenate(
        [np.asarray(beta, dtype=float)[mask]]
        + [np.concatenate([v, o]) for v, o in zip(initial_velocity, zeros0, strict=True)]
    )
    unstable = LogError(
        f"{', '.join(log.name for log in logs)}: the model does not stay finite over the "
        f"logs (sample time {max(log.sample_time for log in logs):.3g} s against the "
        "robot's fastest pole: one RK4 step per sample diverges); log faster or give a "
        "--robot guess closer to the robot"
    )
    if not np.all(np.isfinite(evaluate(theta0)[0])):
        raise unstable
    solution = least_squares(
        lambda th: evaluate(th)[0],
        theta0,
        jac=lambda th: evaluate(th)[1],
        method="lm",
        x_scale="jac",
        max_nfev=max_evaluations,
    )
    residual, jacobian, sims = evaluate(solution.x)
    if not (np.all(np.isfinite(residual)) and np.all(np.isfinite(jacobian))):
        raise unstable
    full, velocities, zeros = unpack(solution.x)
    # Covariance over every fitted parameter (the nuisance ones included), then beta's block.
    rows = [0]
    for log in logs:
        rows.append(rows[-1] + log.n_samples * n)
    jacobians = [
        jacobian[a:b].reshape(-1, n, jacobian.shape[1]) for a, b in itertools.pairwise(rows)
    ]
    residuals = [residual[a:b].reshape(-1, n) for a, b in itertools.pairwise(rows)]
    sandwich, white, lag = covariance(jacobians, residuals, jacobian.shape[1])
    cov = np.zeros((n_beta, n_beta))
    cov_white = np.zeros((n_beta, n_beta))
    index = np.nonzero(mask)[0]
    cov[np.ix_(index, index)] = sandwich[:n_free, :n_free]
    cov_white[np.ix_(index, index)] = white[:n_free, :n_free]
    return Fit(
        beta=full,
        free=tuple(bool(f) for f in mask),
        covariance=cov,
        white_covariance=cov_white,
        initial_velocity=tuple(velocities),
        zeros=tuple(zeros),
        simulations=tuple(sims),
        residual_rms=float(np.sqrt(np.mean(residual**2))),
        lag=lag,
        evaluations=int(solution.nfev),
    )
