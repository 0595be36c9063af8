"""The error a design must cover: the initial error's transient plus what ``|s| <= Phi`` allows.

With the surface of eq. (49), ``s' = e'' + K_d e' + K_p e`` and ``s(0) = 0``,
so for any plant, any load and any control, as long as the surface is the
ISMC's,

.. math::

    e(t) = e_0(t) + (h * s)(t), \\qquad e'(t) = e_0'(t) + (h' * s)(t),

where ``e_0`` is the free response of the nominal error dynamics
``e'' + K_d e' + K_p e = 0`` (eq. (47), ``docs/paper_equations.md``) from the
initial error ``e(0) = P_des(0) - P_w(0)``, ``e'(0) = P_des'(0)`` (the robot
starts at rest), and ``h`` is the impulse response of ``p/(p^2 + K_d p + K_p)``.
Hence ``|s| <= Phi`` gives the **error envelope**

.. math::

    |e(t)| \\le |e_0(t)| + \\|h\\|_1 \\Phi, \\qquad |e'(t)| \\le |e_0'(t)| + (1 + \\|g\\|_1) \\Phi

(the gains of :func:`design.bounds.error_gains`): the transient from the
initial pose decays with the PD poles, and the printed bound ``||h||_1 Phi``
is what remains. :func:`error_envelope` evaluates it on the sampled reference
of each design scenario; :mod:`design.envelope` (the velocity the voltage
bound covers) and :mod:`design.certificate` (the voltage the law needs) use it.

The heading error is wrapped to ``(-pi, pi]`` (``docs/paper_equations.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from omni_toolbox.scenarios import Scenario
from omni_toolbox.trajectories import Reference

__all__ = [
    "REFERENCE_SAMPLES",
    "ScenarioSamples",
    "error_envelope",
    "expm_small",
    "free_response",
    "initial_error",
    "orbit",
    "residual_over_box",
    "sample_scenario",
    "steady_residual",
]

Array = npt.NDArray[np.float64]

STEADY_WINDOW = 1.0
"""The final window the steady error is measured over, s (``omni_toolbox.metrics``' default)."""

REFERENCE_SAMPLES = 4001
"""Samples of each design scenario's reference over its duration (1 ms for the paper's 4 s)."""


@dataclass(frozen=True, slots=True, eq=False)
class ScenarioSamples:
    """One design scenario's reference on a uniform time grid, and its initial error."""

    scenario: Scenario
    times: Array
    """``(N,)``, s, from 0 to the scenario's duration."""
    reference: Reference
    """``P_des``, ``P_des'``, ``P_des''`` at ``times``, each ``(N, 3)``."""
    error: Array
    """``e(0) = P_des(0) - P_w(0)``, m, m, rad (heading wrapped)."""
    rate: Array
    """``e'(0) = P_des'(0)``: the robot starts at rest, m/s, m/s, rad/s."""
    _free: dict[tuple[float, ...], tuple[Array, Array]] = field(default_factory=dict, repr=False)

    def free(self, kp: Array, kd: Array) -> tuple[Array, Array]:
        """:func:`free_response` from this scenario's initial error; cached per gains."""
        key = (*np.asarray(kp, dtype=float).tolist(), *np.asarray(kd, dtype=float).tolist())
        if key not in self._free:
            self._free[key] = free_response(kp, kd, self.error, self.rate, self.times)
        return self._free[key]


def initial_error(scenario: Scenario) -> tuple[Array, Array]:
    """``e(0)`` and ``e'(0)`` of eq. (30) for a robot at rest at the scenario's initial pose."""
    start = scenario.trajectory.evaluate(0.0)
    error = np.asarray(start.pose, dtype=float) - np.asarray(scenario.initial_pose, dtype=float)
    error[2] = math.remainder(float(error[2]), 2.0 * math.pi)
    return error, np.asarray(start.velocity, dtype=float).copy()


def sample_scenario(scenario: Scenario, samples: int = REFERENCE_SAMPLES) -> ScenarioSamples:
    """The reference of ``scenario`` at ``samples`` uniform times and its initial error."""
    times = np.linspace(0.0, float(scenario.duration), samples)
    reference = scenario.trajectory.evaluate(times)
    error, rate = initial_error(scenario)
    return ScenarioSamples(scenario, times, reference, error, rate)


def orbit(step: Array, start: Array, count: int) -> Array:
    """``x_k = step^k x_0`` for ``k = 0 .. count - 1``, by doubling (few matrix products).

    ``step`` has shape ``(..., n, n)``, ``start`` ``(..., n)``; the result
    ``(..., count, n)``.
    """
    states = start[..., None, :]
    power = step
    while states.shape[-2] < count:
        # [x_0 .. x_{m-1}] -> [x_0 .. x_{2m-1}] with x_{m+j} = step^m x_j.
        states = np.concatenate([states, states @ np.swapaxes(power, -1, -2)], axis=-2)
        power = power @ power
    return states[..., :count, :]


def expm_small(matrices: Array) -> Array:
    """``exp(A)`` of a batch of small matrices ``(..., n, n)``: scaling and squaring of Taylor.

    Scaled until the 1-norm is at most 1/2, then 18 Taylor terms (truncation below
    ``0.5^18 / 18!``, far under round-off) and squared back. Pure NumPy: SciPy's
    ``expm`` costs milliseconds per call on small matrices when BLAS threads are busy.
    """
    norm = float(np.max(np.sum(np.abs(matrices), axis=-2), initial=0.0))
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    scaled = matrices / 2.0**squarings
    identity = np.broadcast_to(np.eye(matrices.shape[-1]), matrices.shape)
    result = identity.copy()
    term = identity.copy()
    for k in range(1, 19):
        term = term @ scaled / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def free_response(
    kp: Array, kd: Array, error: Array, rate: Array, times: Array
) -> tuple[Array, Array]:
    """``e_0(t)`` and ``e_0'(t)`` of ``e'' + K_d e' + K_p e = 0`` per axis, each ``(N, 3)``.

    ``kp``, ``kd``, ``error``, ``rate`` have shape ``(3,)``; ``times`` is a
    uniform grid from 0. Exact at the grid points (matrix exponential of one
    grid step, then :func:`orbit`).
    """
    step = float(times[1] - times[0]) if len(times) > 1 else 0.0
    system = np.zeros((3, 2, 2))
    system[:, 0, 1] = 1.0
    system[:, 1, 0] = -np.asarray(kp, dtype=float)
    system[:, 1, 1] = -np.asarray(kd, dtype=float)
    transition = expm_small(system * step)
    start = np.stack([np.asarray(error, dtype=float), np.asarray(rate, dtype=float)], axis=-1)
    states = orbit(transition, start, len(times))  # (3, N, 2)
    return states[:, :, 0].T.copy(), states[:, :, 1].T.copy()


def error_envelope(
    samples: ScenarioSamples,
    kp: Array,
    kd: Array,
    phi: Array,
    gains: tuple[Array, Array],
) -> tuple[Array, Array]:
    """Bounds of ``|e(t)|`` and ``|e'(t)|`` on the scenario's grid (module docstring), ``(N, 3)``.

    ``gains`` are the L-inf gains ``(||h||_1, 1 + ||g||_1)`` per axis from ``s``
    to ``e`` and ``e'`` (:func:`design.bounds.error_gains`); ``phi`` is ``Phi``.
    """
    e0, de0 = samples.free(kp, kd)
    to_error, to_rate = gains
    return np.abs(e0) + to_error * phi, np.abs(de0) + to_rate * phi


def steady_residual(
    samples: ScenarioSamples, kp: Array, kd: Array, window: float = STEADY_WINDOW
) -> Array:
    """Bound of ``|e_0(t)|`` over the last ``window`` s of the scenario, per axis, ``(3,)``.

    ``e_0`` is the free response of ``e'' + K_d e' + K_p e = 0`` (eq. (47)) from the
    scenario's initial error (:func:`free_response`, exact at the grid points). The
    steady error ``|e| <= |e_0| + ||h||_1 Phi`` (module docstring) holds the printed
    ``||h||_1 Phi`` only once ``e_0`` has died out; this is what is left of it. Between
    grid points ``|e_0|`` moves by at most one grid step times ``max |e_0'|``, which is
    added, so the value bounds every time of the window, not only the samples.
    """
    e0, de0 = samples.free(kp, kd)
    inside = samples.times >= samples.times[-1] - window
    step = float(samples.times[1] - samples.times[0]) if len(samples.times) > 1 else 0.0
    peak = np.max(np.abs(e0[inside]), axis=0, initial=0.0)
    return peak + step * np.max(np.abs(de0[inside]), axis=0, initial=0.0)


def residual_over_box(
    kp: Array,
    kd: Array,
    error: Array,
    rate: Array,
    duration: float,
    *,
    window: float = STEADY_WINDOW,
    samples: int = REFERENCE_SAMPLES,
) -> Array:
    """Bound of ``|e_0(t)|`` over the last ``window`` s for a box of initial errors, ``(3,)``.

    Like :func:`steady_residual`, for every start with ``|e(0)| <= error`` and
    ``|e'(0)| <= rate`` per axis (m or rad, m/s or rad/s) instead of one scenario's:
    ``e_0`` is linear in the start, ``e_0(t) = a(t) e(0) + b(t) e'(0)``, so
    ``|e_0(t)| <= |a(t)| error + |b(t)| rate``. A campaign whose initial poses are
    spread around a scenario's is judged with it (eq. (47)'s free response).
    """
    times = np.linspace(0.0, float(duration), samples)
    ones, zeros = np.ones(3), np.zeros(3)
    a, da = free_response(kp, kd, ones, zeros, times)
    b, db = free_response(kp, kd, zeros, ones, times)
    error, rate = np.abs(np.asarray(error, dtype=float)), np.abs(np.asarray(rate, dtype=float))
    e0 = np.abs(a) * error + np.abs(b) * rate
    de0 = np.abs(da) * error + np.abs(db) * rate
    inside = times >= times[-1] - window
    step = float(times[1] - times[0]) if samples > 1 else 0.0
    peak = np.max(e0[inside], axis=0, initial=0.0)
    return peak + step * np.max(de0[inside], axis=0, initial=0.0)
