"""The statistics of the residual diagnostics, per log, wheel and signal.

What they test and why: :mod:`omni_toolbox.identify.diagnostics` (the verdict over them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.stats import chi2, norm

__all__ = [
    "ALPHA",
    "BAND_LAGS",
    "LAGS",
    "ResidualTest",
    "quantisation_mean",
    "quantisation_null",
    "residual_test",
]

Array = npt.NDArray[np.float64]

LAGS = 25
"""Lags ``K`` of the autocorrelation and of the cross-correlation (MATLAB ``resid``'s default)."""

BAND_LAGS = 250
"""Lags ``M`` of the Bartlett sum in the cross-correlation's band."""

ALPHA = 0.001
"""Family-wise false-misfit rate of the verdict (Bonferroni over every test)."""

DRAWS = 100
"""Encoder phases drawn for the quantisation null of the whiteness test."""

_Z99 = 2.5758293035489004


def _autocorrelations(residuals: Array, lags: int) -> Array:
    """``rho(1..lags)`` of each row of ``residuals`` ``(B, N)`` (centred), by direct sums."""
    centred = residuals - residuals.mean(axis=1, keepdims=True)
    power = np.einsum("bk,bk->b", centred, centred)
    power = np.where(power > 0, power, 1.0)
    return np.stack(
        [
            np.einsum("bk,bk->b", centred[:, :-j], centred[:, j:]) / power
            for j in range(1, lags + 1)
        ],
        axis=1,
    )


def quantisation_mean(signal: Array, quantum: float, lags: int) -> Array:
    """The mean of :func:`quantisation_null` in closed form, ``rho_0(1..lags)``.

    For a phase uniform over a count, the sawtooth error ``e`` has
    ``E[e_k e_(k+j)] = q^2 (1/12 - f (1 - f) / 2)`` with ``f`` the fractional part of
    ``(phi_(k+j) - phi_k) / q``: so ``rho_0(j) = mean_k (1 - 6 f (1 - f))``.
    """
    values = []
    for j in range(1, lags + 1):
        f = np.mod((signal[j:] - signal[:-j]) / quantum, 1.0)
        values.append(float(np.mean(1.0 - 6.0 * f * (1.0 - f))))
    return np.array(values)


def quantisation_null(
    signal: Array, quantum: float, lags: int, *, draws: int = DRAWS, seed: int = 0
) -> Array:
    """Autocorrelations ``(draws, lags)`` of the residual an exact model would leave.

    The log's counts are ``floor((phi + z) / q)`` with an unknown encoder phase
    ``z``; with the model exact, ``phi`` is the fitted ``signal`` and the residual
    is the quantisation error alone. Each draw quantises ``signal`` at a phase
    uniform in ``[0, q)`` (the encoders' power-on position): at a few counts per
    sample the error is white, at a fraction of a count per sample it is a
    sawtooth whose autocorrelation the whiteness test must not call a misfit.
    """
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0.0, quantum, (draws, 1))
    quantised = quantum * np.floor((signal[None, :] + phases) / quantum)
    return _autocorrelations(signal[None, :] - quantised, lags)


def _correlations(x: Array, y: Array, lags: int) -> Array:
    """``rho_xy(tau) = sum_t x_t y_(t+tau) / (N s_x s_y)`` for ``tau = -lags..lags`` (centred)."""
    count = len(x)
    x = x - x.mean()
    y = y - y.mean()
    scale = math.sqrt(float(x @ x) * float(y @ y))
    size = 1 << (2 * count - 1).bit_length()
    spectrum = np.conj(np.fft.rfft(x, size)) * np.fft.rfft(y, size)
    full = np.fft.irfft(spectrum, size)
    lags = min(lags, count - 1)
    values = np.concatenate([full[size - lags :], full[: lags + 1]])
    return values / scale if scale > 0 else np.zeros(2 * lags + 1)


@dataclass(frozen=True)
class ResidualTest:
    """The diagnostics of one wheel of one log (module docstring)."""

    log: str
    role: str  # "estimation" or "validation"
    wheel: int  # 1-based
    samples: int
    rms: float  # rad
    autocorrelation: Array  # lags 1..K
    band: float  # the 99 % band of the autocorrelation
    ljung_box: float
    ljung_box_p: float
    cross_lags: npt.NDArray[np.int64]  # -K..K
    cross: Array  # (n_inputs, 2K + 1)
    cross_band: Array  # (n_inputs,): the 99 % band per input
    cross_z: Array  # (n_inputs,): the largest |rho| / sigma
    cross_p: Array  # (n_inputs,): Bonferroni over the lags
    null_autocorrelation: Array  # lags 1..K: what quantisation alone leaves (0: white)
    ljung_box_scale: float  # Q's null is scale * chi2(dof)
    ljung_box_dof: float
    quantity: str = "wheel_angle"  # or "current" (rms in A)

    def to_json(self) -> dict[str, Any]:
        """This wheel's entry of ``diagnostics.logs[...].wheels``."""
        return {
            "wheel": self.wheel,
            "signal": self.quantity,
            "rms_A" if self.quantity == "current" else "rms_rad": self.rms,
            "autocorrelation": [float(v) for v in self.autocorrelation],
            "autocorrelation_band99": self.band,
            "quantisation_autocorrelation": [float(v) for v in self.null_autocorrelation],
            "ljung_box": {
                "Q": self.ljung_box,
                "dof": self.ljung_box_dof,
                "scale": self.ljung_box_scale,
                "p_value": self.ljung_box_p,
            },
            "cross_correlation": [
                {
                    "input": f"u_{j + 1}",
                    "lags": [int(v) for v in self.cross_lags],
                    "values": [float(v) for v in self.cross[j]],
                    "band99": float(self.cross_band[j]),
                    "max_z": float(self.cross_z[j]),
                    "p_value": float(self.cross_p[j]),
                }
                for j in range(self.cross.shape[0])
            ],
        }


def _ljung_box(
    auto: Array, count: int, null: Array | None
) -> tuple[float, float, Array, float, float]:
    """``(Q, p, null mean, scale, dof)``: the portmanteau about the null's mean autocorrelation.

    With no quantisation null, or one whose mean autocorrelation is within
    ``1/sqrt(N)`` of 0 at every lag (a white quantiser), ``Q ~ chi2(K)``;
    otherwise ``Q`` about the null mean is referred to ``a chi2(nu)`` matched to the
    null draws' mean and variance (Satterthwaite).
    """
    lags = len(auto)
    weights = count * (count + 2) / (count - np.arange(1, lags + 1))
    mean = np.zeros(lags)
    scale, dof = 1.0, float(lags)
    if null is not None and np.max(np.abs(null.mean(axis=0))) > 1.0 / math.sqrt(count):
        mean = null.mean(axis=0)
        draws = ((null - mean) ** 2) @ weights
        first, spread = float(draws.mean()), float(draws.var(ddof=1))
        if first > 0 and spread > 0:
            scale, dof = spread / (2 * first), 2 * first**2 / spread
    q = float(((auto - mean) ** 2) @ weights)
    return q, float(chi2.sf(q / scale, dof)), mean, scale, dof


def residual_test(
    log: str,
    role: str,
    wheel: int,
    residual: Array,
    inputs: Array,
    signal: Array | None = None,
    quantum: float | None = None,
    input_autocorrelations: Sequence[Array] | None = None,
    quantity: str = "wheel_angle",
) -> ResidualTest:
    """The tests of one wheel's residual of one log (:mod:`.diagnostics`)."""
    count = len(residual)
    both = _correlations(residual, residual, max(LAGS, BAND_LAGS))
    middle = (len(both) - 1) // 2
    auto_all = both[middle:]  # lags 0..M
    lags = min(LAGS, count - 1)
    auto = auto_all[1 : lags + 1]
    null = None
    if signal is not None and quantum is not None:
        mean = quantisation_mean(signal, quantum, lags)
        if np.max(np.abs(mean)) > 1.0 / math.sqrt(count):  # else white: chi2(K) holds
            null = quantisation_null(signal, quantum, lags, seed=wheel)
    q, p_value, null_mean, scale, dof = _ljung_box(auto, count, null)
    crosses, bands, zs, ps = [], [], [], []
    cross_lags = np.arange(-lags, lags + 1)
    for j in range(inputs.shape[1]):
        u = inputs[:, j]
        cross = _correlations(u, residual, lags)
        auto_u = (
            _correlations(u, u, BAND_LAGS)
            if input_autocorrelations is None
            else input_autocorrelations[j]
        )
        m = (len(auto_u) - 1) // 2
        width = min(m, len(auto_all) - 1)
        # sum over k = -M..M of w_k^2 rho_u(k) rho_e(k) (both even in k), w the Bartlett
        # window: each windowed autocorrelation has a non-negative spectrum, so the sum
        # (their spectra's inner product) cannot come out negative as the raw one can.
        taper = (1.0 - np.arange(width + 1) / (width + 1.0)) ** 2
        product = taper * auto_u[m : m + width + 1] * auto_all[: width + 1]
        variance = max(float(product[0] + 2.0 * product[1:].sum()), 1.0) / count
        sigma = math.sqrt(variance)
        z = float(np.max(np.abs(cross)) / sigma) if np.any(cross) else 0.0
        crosses.append(cross)
        bands.append(_Z99 * sigma)
        zs.append(z)
        ps.append(min(1.0, len(cross) * 2.0 * float(norm.sf(z))))
    return ResidualTest(
        log=log,
        role=role,
        wheel=wheel,
        samples=count,
        rms=float(np.sqrt(np.mean((residual - residual.mean()) ** 2))),
        autocorrelation=auto,
        band=_Z99 / math.sqrt(count),
        ljung_box=q,
        ljung_box_p=p_value,
        null_autocorrelation=null_mean,
        ljung_box_scale=scale,
        ljung_box_dof=dof,
        cross_lags=cross_lags,
        cross=np.array(crosses),
        cross_band=np.array(bands),
        cross_z=np.array(zs),
        cross_p=np.array(ps),
        quantity=quantity,
    )
