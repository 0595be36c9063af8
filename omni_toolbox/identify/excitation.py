"""Excitation design: wheel voltages rich enough to identify every group of eq. (9).

Two kinds, both zero-mean per wheel and faded in and out over
:data:`FADE` s so the robot starts and ends at rest:

* ``"multisine"``: per wheel a sum of sines at log-spaced frequencies in
  ``[f_lo, f_hi]``; the frequencies are dealt to the wheels in turn, so the
  wheels are uncorrelated and every body axis (x, y, theta) is driven. The
  phases are random (``seed``); of 20 draws the one of lowest crest factor is kept.
* ``"prbs"``: a random binary sequence per wheel, Manchester coded (each bit
  is ``+a, -a`` or ``-a, +a``), so it has no DC content and the robot does
  not drift.

The band is set by the nominal robot: ``f_hi`` is twice its fastest velocity
pole (eigenvalues of ``A_w``, eq. (9)), at most a tenth of the sample rate;
``f_lo`` starts at a tenth of its slowest pole. The nominal robot is simulated
(:func:`omni_toolbox.identify._plant.simulate_open_loop`) and the amplitude is
scaled down until it stays within ``max_travel`` of its start; if that would
take the amplitude below a fifth of the request, ``f_lo`` is raised instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from omni_toolbox import model
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.identify._plant import simulate_open_loop
from omni_toolbox.params import RobotParams

__all__ = ["FADE", "Excitation", "design_excitation"]

Array = npt.NDArray[np.float64]

FADE = 0.25
"""Length of the cosine fade-in and fade-out, s."""

_TONES_PER_WHEEL = 12
_DRAWS = 20


@dataclass(frozen=True)
class Excitation:
    """A designed voltage profile.

    Attributes
    ----------
    t : ndarray, shape (N,)
        s, from 0 at the sample rate.
    voltage : ndarray, shape (N, n)
        V; ``|voltage| <= amplitude <= voltage_limit``.
    kind : {"multisine", "prbs"}
    amplitude : float
        Peak voltage per wheel after the travel scaling, V.
    band : tuple of float
        ``(f_lo, f_hi)``, Hz: the band that holds 90 % of the signal power
        (5 % to 95 % of its cumulative spectrum).
    predicted_travel : float
        Largest distance of the nominal robot from its start, m.
    predicted_rotation : float
        Largest heading change of the nominal robot, rad.
    """

    t: Array
    voltage: Array
    kind: str
    amplitude: float
    band: tuple[float, float]
    predicted_travel: float
    predicted_rotation: float


def _fade(t: Array, duration: float) -> Array:
    ramp = min(FADE, duration / 4.0)
    window = np.ones_like(t)
    rising = t < ramp
    window[rising] = 0.5 - 0.5 * np.cos(math.pi * t[rising] / ramp)
    falling = t > duration - ramp
    window[falling] = 0.5 - 0.5 * np.cos(math.pi * (duration - t[falling]) / ramp)
    return window


def _multisine(t: Array, n: int, f_lo: float, f_hi: float, rng: np.random.Generator) -> Array:
    count = _TONES_PER_WHEEL * n
    frequencies = np.geomspace(f_lo, f_hi, count)
    best, best_crest = np.zeros((len(t), n)), math.inf
    for _ in range(_DRAWS):
        phases = rng.uniform(0.0, 2.0 * math.pi, count)
        signal = np.zeros((len(t), n))
        for k, (frequency, phase) in enumerate(zip(frequencies, phases, strict=True)):
            signal[:, k % n] += np.sin(2.0 * math.pi * frequency * t + phase)
        crest = float(np.max(np.abs(signal)) / np.sqrt(np.mean(signal**2)))
        if crest < best_crest:
            best, best_crest = signal, crest
    return best / np.max(np.abs(best), axis=0)


def _prbs(t: Array, n: int, f_hi: float, rng: np.random.Generator) -> Array:
    bit = 1.5 / f_hi  # a Manchester code's power peaks near 0.74 / bit: at half of f_hi
    index = np.floor(t / bit).astype(int)
    half = (t / bit - index) >= 0.5
    bits = rng.choice((-1.0, 1.0), size=(index[-1] + 1, n))
    signal = bits[index]
    signal[half] *= -1.0
    return signal


def _band(voltage: Array, sample_time: float) -> tuple[float, float]:
    spectrum = np.sum(np.abs(np.fft.rfft(voltage, axis=0)) ** 2, axis=1)
    spectrum[0] = 0.0
    frequency = np.fft.rfftfreq(voltage.shape[0], sample_time)
    cumulative = np.cumsum(spectrum) / np.sum(spectrum)
    low = frequency[int(np.searchsorted(cumulative, 0.05))]
    high = frequency[min(int(np.searchsorted(cumulative, 0.95)), len(frequency) - 1)]
    return float(low), float(high)


def _travel(robot: RobotParams, t: Array, voltage: Array) -> tuple[float, float]:
    states = simulate_open_loop(robot, t, voltage)
    distance = float(np.max(np.hypot(states[:, 0], states[:, 1])))
    return distance, float(np.max(np.abs(states[:, 2])))


def design_excitation(
    robot: RobotParams,
    *,
    duration: float,
    amplitude: float | None = None,
    kind: Literal["multisine", "prbs"] = "multisine",
    max_travel: float = 0.5,
    sample_rate: float = 1000.0,
    seed: int = 0,
) -> Excitation:
    """Design a per-wheel voltage profile for the nominal ``robot`` (module docstring).

    Parameters
    ----------
    robot : RobotParams
        The nominal robot: its voltage limit and its poles set the band.
    duration : float
        s, > 4 * FADE.
    amplitude : float, optional
        Peak voltage per wheel requested, V, in ``(0, voltage_limit]``; default
        half the voltage limit. It is lowered to keep within ``max_travel``.
    kind : {"multisine", "prbs"}
    max_travel : float
        Largest distance from the start the nominal robot may reach, m, > 0.
    sample_rate : float
        Hz, > 0.
    seed : int
        Seed of the phases (multisine) or bits (prbs).

    Raises
    ------
    ParameterError
        Naming the option with a bad value, or when no amplitude above a fifth
        of the request keeps the robot within ``max_travel``.
    """
    if kind not in ("multisine", "prbs"):
        raise ParameterError(f"--kind must be multisine or prbs, got {kind!r}")
    if not (math.isfinite(sample_rate) and sample_rate > 0.0):
        raise ParameterError(f"--sample-rate must be a finite number > 0 Hz, got {sample_rate!r}")
    if not (math.isfinite(duration) and duration > 4.0 * FADE):
        raise ParameterError(f"--duration must be a number > {4 * FADE:g} s, got {duration!r}")
    if not (math.isfinite(max_travel) and max_travel > 0.0):
        raise ParameterError(f"--max-travel must be a finite number > 0 m, got {max_travel!r}")
    limit = robot.voltage_limit
    requested = 0.5 * limit if amplitude is None else amplitude
    if not (math.isfinite(requested) and 0.0 < requested <= limit):
        raise ParameterError(
            f"--amplitude must be a number in (0, {limit:g}] V (the voltage limit), "
            f"got {requested!r}"
        )
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"--seed must be a whole number >= 0, got {seed!r}")
    sample_time = 1.0 / sample_rate
    t: Array = np.arange(round(duration * sample_rate) + 1, dtype=float) * sample_time
    damping, _ = model.dynamics_matrices(robot, 0.0)
    poles = np.abs(np.linalg.eigvals(damping)) / (2.0 * math.pi)  # Hz
    f_hi = min(2.0 * float(np.max(poles)), 0.1 * sample_rate)
    f_lo = max(0.1 * float(np.min(poles)), 2.0 / duration)
    window = _fade(t, t[-1])
    gain = requested
    for _ in range(12):
        rng = np.random.default_rng(seed)
        if kind == "multisine":
            shape = _multisine(t, robot.n_wheels, min(f_lo, 0.5 * f_hi), f_hi, rng)
        else:
            shape = _prbs(t, robot.n_wheels, f_hi, rng)
        voltage = gain * shape * window[:, None]
        travel, rotation = _travel(robot, t, voltage)
        if travel <= max_travel:
            return Excitation(
                t=t,
                voltage=voltage,
                kind=kind,
                amplitude=gain,
                band=_band(voltage, sample_time),
                predicted_travel=travel,
                predicted_rotation=rotation,
            )
        scaled = 0.9 * gain * max_travel / travel
        if scaled >= 0.2 * requested:
            gain = scaled
        elif kind == "multisine":
            f_lo *= 2.0  # low tones carry the robot away; drop them
        else:
            f_hi *= 2.0  # shorter bits, less travel per bit
            if f_hi > 0.25 * sample_rate:
                break
    raise ParameterError(
        f"--max-travel {max_travel:g} m cannot be kept with an amplitude of at least "
        f"{0.2 * requested:g} V over {duration:g} s; allow more travel or a lower --amplitude"
    )
