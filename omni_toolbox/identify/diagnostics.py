"""Residual diagnostics of an identification: is the robot its model?

Grey-box practice (Ljung, *System Identification*, 2nd ed., sec. 16.6; MATLAB
``resid``): a model that explains the logs leaves residuals that are white and
uncorrelated with the past inputs. Per log and wheel, with the output-error
residual ``e_k = phi_sim + o - phi_measured`` (rad) and ``N`` samples:

* **whiteness**: the residual autocorrelation ``rho_e(k)``, ``k = 1..K``
  (:data:`LAGS`), with its 99 % band ``+-2.576/sqrt(N)`` (white noise), and the
  Ljung-Box portmanteau ``Q = N (N + 2) sum_k rho_e(k)^2 / (N - k)``, chi-square
  with ``K`` degrees of freedom under whiteness;
* **input-residual**: the cross-correlation ``rho_ue(tau)`` of each wheel's
  voltage ``u_j`` with the residual, ``tau = -K..K`` (``tau > 0``: the residual
  after the input), with its 99 % band ``+-2.576 sigma``, ``sigma^2 = (1/N)
  sum_|k|<=M rho_u(k) rho_e(k)`` (Bartlett's formula for two independent series,
  ``M`` = :data:`BAND_LAGS`; it reduces to ``1/N`` for a white residual); its test
  statistic is the largest ``|rho_ue(tau)| / sigma`` over the lags, with a
  Bonferroni p-value ``(2K + 1) P(|Z| > z)``;
* the fit % of the wheel angles (estimation logs; held-out logs with the
  parameters held).

The verdict is ``"misfit"`` when any test's p-value is below
``ALPHA / (number of tests)`` (Bonferroni over every log, wheel and test, so an
exact model is called a misfit in at most :data:`ALPHA` of experiments), else
``"consistent"``. Held-out logs are tested as the estimation logs are.
A misfit means the model's statistical 95 % intervals are not intervals of the
true robot: they describe the noise, not the model error.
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
    "Diagnostics",
    "ResidualTest",
    "diagnose",
]

Array = npt.NDArray[np.float64]

LAGS = 25
"""Lags ``K`` of the autocorrelation and of the cross-correlation (MATLAB ``resid``'s default)."""

BAND_LAGS = 250
"""Lags ``M`` of the Bartlett sum in the cross-correlation's band."""

ALPHA = 0.001
"""Family-wise false-misfit rate of the verdict (Bonferroni over every test)."""

_Z99 = 2.5758293035489004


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

    def to_json(self) -> dict[str, Any]:
        """This wheel's entry of ``diagnostics.logs[...].wheels``."""
        return {
            "wheel": self.wheel,
            "rms_rad": self.rms,
            "autocorrelation": [float(v) for v in self.autocorrelation],
            "autocorrelation_band99": self.band,
            "ljung_box": {
                "Q": self.ljung_box,
                "dof": len(self.autocorrelation),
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


def _test(log: str, role: str, wheel: int, residual: Array, inputs: Array) -> ResidualTest:
    count = len(residual)
    both = _correlations(residual, residual, max(LAGS, BAND_LAGS))
    middle = (len(both) - 1) // 2
    auto_all = both[middle:]  # lags 0..M
    lags = min(LAGS, count - 1)
    auto = auto_all[1 : lags + 1]
    ks = np.arange(1, lags + 1)
    q = float(count * (count + 2) * np.sum(auto**2 / (count - ks)))
    crosses, bands, zs, ps = [], [], [], []
    cross_lags = np.arange(-lags, lags + 1)
    for j in range(inputs.shape[1]):
        u = inputs[:, j]
        cross = _correlations(u, residual, lags)
        auto_u = _correlations(u, u, BAND_LAGS)
        m = (len(auto_u) - 1) // 2
        width = min(m, len(auto_all) - 1)
        # sum over k = -M..M of rho_u(k) rho_e(k): both are even in k.
        product = auto_u[m : m + width + 1] * auto_all[: width + 1]
        variance = max(float(product[0] + 2.0 * product[1:].sum()), 1e-12) / count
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
        ljung_box_p=float(chi2.sf(q, lags)),
        cross_lags=cross_lags,
        cross=np.array(crosses),
        cross_band=np.array(bands),
        cross_z=np.array(zs),
        cross_p=np.array(ps),
    )


@dataclass(frozen=True)
class Diagnostics:
    """Every :class:`ResidualTest`, the fit %, the verdict and its reasons."""

    tests: tuple[ResidualTest, ...]
    fit_percent: dict[str, float]
    validation_fit_percent: dict[str, float]
    verdict: str
    reasons: tuple[dict[str, Any], ...]
    threshold: float

    @property
    def misfit(self) -> bool:
        """Whether the verdict is ``"misfit"``."""
        return self.verdict == "misfit"

    def summary(self) -> str:
        """One line: the verdict and its first reasons."""
        if not self.misfit:
            return (
                f"consistent: residuals white and uncorrelated with the inputs "
                f"({len(self.tests)} log-wheel pairs, family-wise level {ALPHA:g})"
            )
        parts = [describe(reason) for reason in self.reasons[:3]]
        more = len(self.reasons) - len(parts)
        tail = f"; and {more} more" if more > 0 else ""
        return "misfit: " + "; ".join(parts) + tail

    def to_json(self) -> dict[str, Any]:
        """The ``diagnostics`` object of ``identify --json``."""
        logs: dict[str, dict[str, Any]] = {}
        for test in self.tests:
            entry = logs.setdefault(
                test.log,
                {
                    "role": test.role,
                    "samples": test.samples,
                    "fit_percent": (
                        self.fit_percent
                        if test.role == "estimation"
                        else self.validation_fit_percent
                    ).get(test.log),
                    "wheels": [],
                },
            )
            entry["wheels"].append(test.to_json())
        return {
            "verdict": self.verdict,
            "reasons": list(self.reasons),
            "alpha": ALPHA,
            "per_test_threshold": self.threshold,
            "lags": LAGS,
            "method": (
                "per log and wheel: Ljung-Box on the residual autocorrelation (lags 1..K) "
                "and the largest input-residual cross-correlation over lags -K..K against "
                "Bartlett's band; misfit if any p-value < alpha / number of tests"
            ),
            "logs": logs,
        }


def describe(reason: dict[str, Any]) -> str:
    """A reason as text: which test, which log, wheel and lag."""
    where = f"{reason['log']} wheel {reason['wheel']}"
    if reason["test"] == "whiteness":
        return (
            f"{where}: residuals not white (Ljung-Box Q = {reason['statistic']:.4g} over "
            f"{reason['dof']} lags, p = {reason['p_value']:.2g}; largest autocorrelation "
            f"{reason['value']:.3g} at lag {reason['lag']}, 99 % band {reason['band99']:.3g})"
        )
    return (
        f"{where}: residual correlated with input {reason['input']} (cross-correlation "
        f"{reason['value']:.3g} at lag {reason['lag']}, 99 % band {reason['band99']:.3g}, "
        f"p = {reason['p_value']:.2g})"
    )


def diagnose(
    entries: Sequence[tuple[str, str, Array, Array]],
    fit_percent: dict[str, float],
    validation_fit_percent: dict[str, float],
) -> Diagnostics:
    """Test every log's residuals (module docstring).

    Parameters
    ----------
    entries : sequence of (name, role, residual, voltage)
        Per log: its name, ``"estimation"`` or ``"validation"``, the residual
        ``(N, n)`` in rad and the logged voltages ``(N, n)``.
    fit_percent, validation_fit_percent : dict
        Fit % per log name.
    """
    tests = []
    for name, role, residual, voltage in entries:
        for wheel in range(residual.shape[1]):
            tests.append(_test(name, role, wheel + 1, residual[:, wheel], voltage))
    count = sum(1 + len(test.cross_p) for test in tests)
    threshold = ALPHA / max(count, 1)
    reasons: list[tuple[float, dict[str, Any]]] = []
    for test in tests:
        if not test.ljung_box_p >= threshold:  # NaN counts as a failure
            k = int(np.argmax(np.abs(test.autocorrelation)))
            reasons.append(
                (
                    test.ljung_box_p,
                    {
                        "test": "whiteness",
                        "log": test.log,
                        "role": test.role,
                        "wheel": test.wheel,
                        "lag": k + 1,
                        "value": float(test.autocorrelation[k]),
                        "band99": test.band,
                        "statistic": test.ljung_box,
                        "dof": len(test.autocorrelation),
                        "p_value": test.ljung_box_p,
                    },
                )
            )
        for j, p in enumerate(test.cross_p):
            if not p >= threshold:
                k = int(np.argmax(np.abs(test.cross[j])))
                reasons.append(
                    (
                        float(p),
                        {
                            "test": "input-residual",
                            "log": test.log,
                            "role": test.role,
                            "wheel": test.wheel,
                            "input": f"u_{j + 1}",
                            "lag": int(test.cross_lags[k]),
                            "value": float(test.cross[j, k]),
                            "band99": float(test.cross_band[j]),
                            "statistic": float(test.cross_z[j]),
                            "p_value": float(p),
                        },
                    )
                )
    reasons.sort(key=lambda item: item[0] if math.isfinite(item[0]) else -1.0)
    return Diagnostics(
        tests=tuple(tests),
        fit_percent=dict(fit_percent),
        validation_fit_percent=dict(validation_fit_percent),
        verdict="misfit" if reasons else "consistent",
        reasons=tuple(reason for _, reason in reasons),
        threshold=threshold,
    )
