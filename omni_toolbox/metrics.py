"""Performance metrics of a simulated run (:class:`omni_toolbox.simulate.Results`).

All integrals use the trapezoidal rule over the logged samples ``t_k``.
Per axis (order ``conventions.AXES``; m, m, rad):

* ``iae``: integral of ``|e|``, m s (rad s);
* ``rms``: root mean square of ``e``;
* ``max_error``: ``max |e|``;
* ``settling_time``: the first time after which ``|e|`` stays within the band
  ``tolerance`` for good, s (``inf`` if the last sample is outside);
* ``steady_state_error``: ``max |e|`` over the last ``steady_window`` s (default 1 s).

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

__all__ = ["DEFAULT_TOLERANCE", "Metrics", "compute_metrics", "metrics_table"]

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


def _trapezoid(values: Array, t: Array) -> Array:
    return np.asarray(np.trapezoid(values, t, axis=0), dtype=float)


def _settling(error: Array, t: Array, tolerance: Sequence[float]) -> tuple[float, float, float]:
    times = []
    for axis in range(error.shape[1]):
        outside = np.flatnonzero(np.abs(error[:, axis]) > tolerance[axis])
        if outside.size == 0:
            times.append(float(t[0]))
        elif outside[-1] == len(t) - 1:
            times.append(math.inf)
        else:
            times.append(float(t[outside[-1] + 1]))
    return times[0], times[1], times[2]


def compute_metrics(
    t: npt.ArrayLike,
    error: npt.ArrayLike,
    voltage: npt.ArrayLike,
    voltage_limit: float,
    *,
    tolerance: Sequence[float] = DEFAULT_TOLERANCE,
    steady_window: float = 1.0,
) -> Metrics:
    """Metrics of one run from its samples.

    Parameters
    ----------
    t : (N,) increasing times, s.
    error : (N, 3) tracking error ``P_des - P_w``.
    voltage : (N, n) wheel voltages, V.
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
    if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0):
        raise ParameterError(f"t must be at least 2 increasing times, got shape {t.shape}")
    if error.shape != (len(t), len(AXES)):
        raise ParameterError(f"error must have shape ({len(t)}, 3), got {error.shape}")
    if voltage.ndim != 2 or voltage.shape[0] != len(t):
        raise ParameterError(f"voltage must have shape ({len(t)}, n), got {voltage.shape}")
    if len(tolerance) != 3 or any(not (v > 0) for v in tolerance):
        raise ParameterError(f"tolerance must be 3 numbers > 0, got {tuple(tolerance)!r}")
    if not steady_window > 0:
        raise ParameterError(f"steady_window must be > 0 s, got {steady_window!r}")
    duration = t[-1] - t[0]
    window = t >= t[-1] - steady_window
    saturated = np.any(np.abs(voltage) >= voltage_limit * (1 - _SATURATION_RTOL), axis=1)
    # Time in saturation: each sample holds its voltage for the following interval (ZOH).
    held = np.diff(t)
    return Metrics(
        iae=tuple(_trapezoid(np.abs(error), t)),
        rms=tuple(np.sqrt(_trapezoid(error**2, t) / duration)),
        max_error=tuple(np.max(np.abs(error), axis=0)),
        settling_time=_settling(error, t, tolerance),
        steady_state_error=tuple(np.max(np.abs(error[window]), axis=0)),
        effort=float(_trapezoid(np.sum(voltage**2, axis=1), t)),
        chattering=float(np.sum(np.abs(np.diff(voltage, axis=0)))),
        peak_voltage=float(np.max(np.abs(voltage))),
        saturation_time=float(np.sum(held[saturated[:-1]])),
    )


def metrics_table(named: Sequence[tuple[str, Metrics]]) -> str:
    """A plain-text table: one row per metric (and axis), one column per named run."""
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
        if item.name in units:
            for i, axis in enumerate(AXES):
                label = f"{item.name} {axis} [{units[item.name][i]}]"
                rows.append((label, [f"{getattr(m, item.name)[i]:.4g}" for _, m in named]))
        else:
            label = f"{item.name} [{scalar_units[item.name]}]"
            rows.append((label, [f"{getattr(m, item.name):.4g}" for _, m in named]))
    width = max(len(label) for label, _ in rows)
    widths = [max(len(name), *(len(v[i]) for _, v in rows)) for i, name in enumerate(names)]
    lines = [
        " ".join([" " * width] + [name.rjust(w) for name, w in zip(names, widths, strict=True)])
    ]
    for label, values in rows:
        cells = [v.rjust(w) for v, w in zip(values, widths, strict=True)]
        lines.append(" ".join([label.ljust(width), *cells]))
    return "\n".join(lines)
