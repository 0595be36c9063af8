"""Performance metrics of a simulated run (:class:`omni_toolbox.simulate.Results`).

All integrals use the trapezoidal rule over the logged samples ``t_k``.
Per axis (order ``conventions.AXES``; m, m, rad):

* ``iae``: integral of ``|e|``, m s (rad s);
* ``rms``: root mean square of ``e``;
* ``max_error``: ``max |e|``;
* ``settling_time``: the first time after which ``|e|`` stays within the band
  ``tolerance`` for good, s (``inf`` if the last sample is outside);
* ``steady_state_error``: ``max |e|`` over the last ``steady_window`` s (default 1 s).

``max_error`` includes the initial offset (the paper's scenarios start off the
path), so it is often just ``|e(0)|``; :func:`peak_after` gives the peak once
the transient is over, from the PD design's 2 % settling time
(:func:`pd_settling_time`), the window the report uses.

For the voltages ``U_C``:

* ``effort``: integral of ``sum_i u_i^2``, V^2 s;
* ``chattering``: total variation ``sum_k sum_i |u_i(t_{k+1}) - u_i(t_k)|``, V;
* ``peak_voltage``: ``max |u_i|``, V;
* ``saturation_time``: time with at least one wheel at the voltage limit, s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt

from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import ParameterError

__all__ = [
    "DEFAULT_TOLERANCE",
    "BatchMetrics",
    "Metrics",
    "TrackingErrors",
    "batch_metrics",
    "compute_metrics",
    "metrics_table",
    "pd_settling_time",
    "peak_after",
    "peak_voltage",
    "tracking_errors",
]

Array = npt.NDArray[np.float64]

DEFAULT_TOLERANCE = (1e-3, 1e-3, math.radians(0.1))
"""Settling bands: 1 mm on x and y, 0.1 deg on theta."""

# A wheel counts as saturated within this relative distance of the limit.
_SATURATION_RTOL = 1e-9


@dataclass(frozen=True, slots=True)
class Metrics:
    """Metrics of one run (module docstring); per-axis fields are 3-tuples ``(x, y, theta)``."""

    iae: tuple[float, float, float]
    rms: tuple[float, float, float]
    max_error: tuple[float, float, float]
    settling_time: tuple[float, float, float]
    steady_state_error: tuple[float, float, float]
    effort: float
    chattering: float
    peak_voltage: float
    saturation_time: float


@dataclass(frozen=True, slots=True)
class BatchMetrics:
    """The metrics of ``B`` runs as arrays: per-axis fields ``(B, 3)``, the others ``(B,)``."""

    iae: Array
    rms: Array
    max_error: Array
    settling_time: Array
    steady_state_error: Array
    effort: Array
    chattering: Array
    peak_voltage: Array
    saturation_time: Array

    def run(self, index: int) -> Metrics:
        """The metrics of run ``index``."""

        def axes(values: Array) -> tuple[float, float, float]:
            row = values[index]
            return float(row[0]), float(row[1]), float(row[2])

        return Metrics(
            iae=axes(self.iae),
            rms=axes(self.rms),
            max_error=axes(self.max_error),
            settling_time=axes(self.settling_time),
            steady_state_error=axes(self.steady_state_error),
            effort=float(self.effort[index]),
            chattering=float(self.chattering[index]),
            peak_voltage=float(self.peak_voltage[index]),
            saturation_time=float(self.saturation_time[index]),
        )


def _trapezoid_weights(t: Array) -> Array:
    """``w`` with ``sum_k w_k v_k`` the trapezoidal integral of samples ``v_k`` at times ``t_k``."""
    held = np.diff(t)
    weights = np.zeros(len(t))
    weights[:-1] += 0.5 * held
    weights[1:] += 0.5 * held
    return weights


def _trapezoid(values: Array, weights: Array) -> Array:
    """Trapezoidal integral over the sample axis (axis 1 of ``(B, N)`` or ``(B, N, k)``).

    A weighted sum (one matrix product) rather than ``np.trapezoid``, which is
    several times slower along the middle axis of a batch.
    """
    if values.ndim == 2:
        return np.asarray(values @ weights, dtype=float)
    return np.asarray(weights @ values, dtype=float)


def _settling(error: Array, t: Array, tolerance: Array) -> Array:
    """``(B, 3)``: time after the last sample outside the band (``t_0`` if none, inf if last)."""
    outside = np.abs(error) > tolerance
    steps = len(t)
    last = steps - 1 - np.argmax(outside[:, ::-1], axis=1)  # index of the last sample outside
    index = np.minimum(last + 1, steps - 1)
    times = np.where(last == steps - 1, np.inf, t[index])
    return np.where(np.any(outside, axis=1), times, t[0])


def _check_errors(t: Array, error: Array, window: float) -> None:
    if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0):
        raise ParameterError(f"t must be at least 2 increasing times, got shape {t.shape}")
    if error.ndim != 3 or error.shape[1:] != (len(t), len(AXES)):
        raise ParameterError(f"error must have shape (B, {len(t)}, 3), got {error.shape}")
    if not window > 0:
        raise ParameterError(f"steady_window must be > 0 s, got {window!r}")


def _check(
    t: Array, error: Array, voltage: Array, tolerance: Sequence[float], window: float
) -> None:
    _check_errors(t, error, window)
    if voltage.ndim != 3 or voltage.shape[:2] != error.shape[:2]:
        raise ParameterError(
            f"voltage must have shape ({error.shape[0]}, {len(t)}, n), got {voltage.shape}"
        )
    if len(tolerance) != 3 or any(not (v > 0) for v in tolerance):
        raise ParameterError(f"tolerance must be 3 numbers > 0, got {tuple(tolerance)!r}")


def batch_metrics(
    t: npt.ArrayLike,
    error: npt.ArrayLike,
    voltage: npt.ArrayLike,
    voltage_limit: float,
    *,
    tolerance: Sequence[float] = DEFAULT_TOLERANCE,
    steady_window: float = 1.0,
) -> BatchMetrics:
    """Metrics of ``B`` runs at once (e.g. :class:`~omni_toolbox.simulate.BatchResults`).

    Parameters
    ----------
    t : (N,) increasing times, s.
    error : (B, N, 3) tracking errors ``P_des - P_w``.
    voltage : (B, N, n) wheel voltages, V.
    voltage_limit : float
        V, for the time in saturation.
    tolerance : 3 floats
        Settling bands per axis (m, m, rad).
    steady_window : float
        Length of the final window for the steady-state error, s.
    """
    t = np.asarray(t, dtype=float)
    error = np.asarray(error, dtype=float)
    voltage = np.asarray(voltage, dtype=float)
    _check(t, error, voltage, tolerance, steady_window)
    weights = _trapezoid_weights(t)
    magnitude = np.abs(error)
    errors = _tracking_errors(t, error, magnitude, weights, steady_window)
    limit = voltage_limit * (1 - _SATURATION_RTOL)
    saturated = np.any(np.abs(voltage) >= limit, axis=2)
    # Time in saturation: each sample holds its voltage for the following interval (ZOH).
    held = np.diff(t)
    return BatchMetrics(
        iae=_trapezoid(magnitude, weights),
        rms=errors.rms,
        max_error=errors.max_error,
        settling_time=_settling(error, t, np.asarray(tolerance, dtype=float)),
        steady_state_error=errors.steady_state_error,
        effort=_trapezoid(np.sum(voltage**2, axis=2), weights),
        chattering=np.sum(np.abs(np.diff(voltage, axis=1)), axis=(1, 2)),
        peak_voltage=peak_voltage(voltage),
        saturation_time=np.sum(held * saturated[:, :-1], axis=1),
    )


@dataclass(frozen=True, slots=True)
class TrackingErrors:
    """The error metrics of ``B`` runs that need no voltage (module docstring), each ``(B, 3)``."""

    rms: Array
    max_error: Array
    steady_state_error: Array


def _tracking_errors(
    t: Array, error: Array, magnitude: Array, weights: Array, steady_window: float
) -> TrackingErrors:
    window = t >= t[-1] - steady_window
    return TrackingErrors(
        rms=np.sqrt(_trapezoid(error**2, weights) / (t[-1] - t[0])),
        max_error=np.max(magnitude, axis=1),
        steady_state_error=np.max(magnitude[:, window], axis=1),
    )


def peak_voltage(voltage: npt.ArrayLike) -> Array:
    """``max |u_i|`` over the samples and wheels of each of ``B`` runs, ``(B,)``, V.

    ``voltage`` has shape ``(B, N, n)``.
    """
    voltage = np.asarray(voltage, dtype=float)
    if voltage.ndim != 3:
        raise ParameterError(f"voltage must have shape (B, N, n), got {voltage.shape}")
    return np.asarray(np.max(np.abs(voltage), axis=(1, 2)), dtype=float)


def tracking_errors(
    t: npt.ArrayLike, error: npt.ArrayLike, *, steady_window: float = 1.0
) -> TrackingErrors:
    """``rms``, ``max_error`` and ``steady_state_error`` of ``B`` runs, as in :func:`batch_metrics`.

    For callers that need only these (the robustness campaign, per chunk of
    runs): the same definitions, without the cost of the others.

    Parameters
    ----------
    t : (N,) increasing times, s.
    error : (B, N, 3) tracking errors ``P_des - P_w``, m, m, rad.
    steady_window : float
        Length of the final window for the steady-state error, s.
    """
    t = np.asarray(t, dtype=float)
    error = np.asarray(error, dtype=float)
    _check_errors(t, error, steady_window)
    return _tracking_errors(t, error, np.abs(error), _trapezoid_weights(t), steady_window)


def compute_metrics(
    t: npt.ArrayLike,
    error: npt.ArrayLike,
    voltage: npt.ArrayLike,
    voltage_limit: float,
    *,
    tolerance: Sequence[float] = DEFAULT_TOLERANCE,
    steady_window: float = 1.0,
) -> Metrics:
    """Metrics of one run: ``error`` (N, 3), ``voltage`` (N, n); see :func:`batch_metrics`."""
    error, voltage = np.asarray(error, dtype=float), np.asarray(voltage, dtype=float)
    if error.ndim != 2 or voltage.ndim != 2:
        raise ParameterError(
            f"error and voltage must have shapes (N, 3) and (N, n), got {error.shape} and "
            f"{voltage.shape}"
        )
    return batch_metrics(
        t,
        error[None],
        voltage[None],
        voltage_limit,
        tolerance=tolerance,
        steady_window=steady_window,
    ).run(0)


_LABELS = {
    "iae": "integral of |e|",
    "rms": "rms e",
    "max_error": "max |e| (incl. initial offset)",
    "settling_time": "settling time",
    "steady_state_error": "steady |e| (last 1 s)",
    "effort": "effort, integral of sum u^2",
    "chattering": "chattering, total variation of u",
    "peak_voltage": "peak |u|",
    "saturation_time": "time at the voltage limit",
}
"""Readable names of the :class:`Metrics` fields for :func:`metrics_table`."""


def pd_settling_time(kp: float, kd: float, *, band: float = 0.02) -> float:
    """2 % settling time of the nominal PD error, eq. (47), from ``e(0) = 1`` at rest, s.

    ``e'' + K_d e' + K_p e = 0`` in closed form (distinct real, double or
    complex roots); the last time ``|e| > band`` on a grid of 20,001 points
    over ``20 / min |Re lambda|``. ``kp`` in 1/s^2, ``kd`` in 1/s, both > 0.
    """
    if not (kp > 0 and kd > 0 and math.isfinite(kp) and math.isfinite(kd)):
        raise ParameterError(f"kp and kd must be finite and > 0, got {kp!r}, {kd!r}")
    disc = kd * kd - 4.0 * kp
    sigma = -kd / 2.0
    slowest = -sigma if disc <= 0 else (kd - math.sqrt(disc)) / 2.0
    t = np.linspace(0.0, 20.0 / slowest, 20_001)
    if abs(disc) <= 1e-9 * kd * kd:
        e = (1.0 - sigma * t) * np.exp(sigma * t)
    elif disc > 0:
        l1, l2 = sigma + math.sqrt(disc) / 2.0, sigma - math.sqrt(disc) / 2.0
        e = (l2 * np.exp(l1 * t) - l1 * np.exp(l2 * t)) / (l2 - l1)
    else:
        w = math.sqrt(-disc) / 2.0
        e = np.exp(sigma * t) * (np.cos(w * t) - sigma / w * np.sin(w * t))
    outside = np.nonzero(np.abs(e) > band)[0]
    return float(t[min(outside[-1] + 1, t.size - 1)]) if outside.size else 0.0


def peak_after(t: npt.ArrayLike, error: npt.ArrayLike, start: Sequence[float]) -> Array:
    """``max |e|`` per axis over the samples with ``t >= start[axis]``, m, m, rad.

    ``error`` has shape ``(N, 3)`` (one run: result ``(3,)``) or ``(B, N, 3)``
    (result ``(B, 3)``); NaN for an axis whose window holds no sample.
    """
    t = np.asarray(t, dtype=float)
    error = np.asarray(error, dtype=float)
    batch = error if error.ndim == 3 else error[None]
    peaks = np.full((batch.shape[0], 3), np.nan)
    for axis in range(3):
        window = t >= start[axis]
        if np.any(window):
            peaks[:, axis] = np.max(np.abs(batch[:, window, axis]), axis=1)
    return peaks if error.ndim == 3 else peaks[0]


def metrics_table(
    named: Sequence[tuple[str, Metrics]],
    *,
    peaks: Sequence[Sequence[float] | Array] | None = None,
    transient_end: Sequence[float] | None = None,
    tolerance: Sequence[float] = DEFAULT_TOLERANCE,
) -> str:
    """A plain-text table: one row per metric (and axis), one column per named run.

    With ``peaks`` (per run, :func:`peak_after`) and ``transient_end`` (s, per
    axis), a row of the peak error after the transient; the last line states
    the settling band ``tolerance`` (m, m, rad).
    """
    names = [name for name, _ in named]
    rows: list[tuple[str, list[str]]] = []
    units = {
        "iae": ("m s", "m s", "rad s"),
        "rms": ("m", "m", "rad"),
        "max_error": ("m", "m", "rad"),
        "settling_time": ("s", "s", "s"),
        "steady_state_error": ("m", "m", "rad"),
    }
    scalar_units = {
        "effort": "V^2 s",
        "chattering": "V",
        "peak_voltage": "V",
        "saturation_time": "s",
    }
    for item in fields(Metrics):
        name = _LABELS[item.name]
        if item.name in units:
            for i, axis in enumerate(AXES):
                label = f"{name} {axis} [{units[item.name][i]}]"
                rows.append((label, [f"{getattr(m, item.name)[i]:.4g}" for _, m in named]))
        else:
            label = f"{name} [{scalar_units[item.name]}]"
            rows.append((label, [f"{getattr(m, item.name):.4g}" for _, m in named]))
        if item.name == "max_error" and peaks is not None and transient_end is not None:
            for i, axis in enumerate(AXES):
                label = f"peak |e| after t >= {transient_end[i]:.3g} s {axis} [{units['rms'][i]}]"
                rows.append((label, [f"{p[i]:.4g}" for p in peaks]))
    width = max(len(label) for label, _ in rows)
    widths = [max(len(name), *(len(v[i]) for _, v in rows)) for i, name in enumerate(names)]
    lines = [
        " ".join([" " * width] + [name.rjust(w) for name, w in zip(names, widths, strict=True)])
    ]
    for label, values in rows:
        cells = [v.rjust(w) for v, w in zip(values, widths, strict=True)]
        lines.append(" ".join([label.ljust(width), *cells]))
    band = f"{1e3 * tolerance[0]:g} mm (x), {1e3 * tolerance[1]:g} mm (y), "
    band += f"{math.degrees(tolerance[2]):g} deg (theta)"
    lines.append(f"settling time: |e| stays within {band} from then on")
    if peaks is not None and transient_end is not None:
        lines.append("peak |e| after the transient: from the PD design's 2 % settling time")
    return "\n".join(lines)
