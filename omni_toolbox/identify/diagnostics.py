"""Residual diagnostics of an identification: is the robot its model?

Grey-box practice (Ljung, *System Identification*, 2nd ed., sec. 16.6; MATLAB
``resid``): a model that explains the logs leaves residuals that are white and
uncorrelated with the past inputs. Per log and wheel, with the output-error
residual ``e_k = phi_sim + o - phi_measured`` (rad) and ``N`` samples:

* **whiteness**: the residual autocorrelation ``rho_e(k)``, ``k = 1..K``
  (:data:`LAGS`), with its 99 % band ``+-2.576/sqrt(N)`` (white noise), and the
  Ljung-Box portmanteau ``Q = N (N + 2) sum_k rho_e(k)^2 / (N - k)``, chi-square
  with ``K`` degrees of freedom under whiteness. Encoder counts are not white
  noise when a wheel turns a fraction of a count per sample (a 10-kHz log): the
  quantisation error is then a sawtooth. For logged counts the null is therefore
  simulated (:func:`quantisation_null`: the fitted angles quantised at
  :data:`DRAWS` random encoder phases); where its mean autocorrelation leaves
  ``1/sqrt(N)``, ``Q`` is taken about that mean and referred to a scaled
  chi-square matched to the draws;
* **input-residual**: the cross-correlation ``rho_ue(tau)`` of each wheel's
  voltage ``u_j`` with the residual, ``tau = -K..K`` (``tau > 0``: the residual
  after the input), with its 99 % band ``+-2.576 sigma``, ``sigma^2 = (1/N)
  sum_|k|<=M w_k^2 rho_u(k) rho_e(k)`` (Bartlett's formula for two independent
  series, ``M`` = :data:`BAND_LAGS`, tapered by the Bartlett window ``w_k = 1 -
  |k|/(M + 1)`` so that it cannot come out negative, and at least ``1/N``, its
  value for a white residual); its test
  statistic is the largest ``|rho_ue(tau)| / sigma`` over the lags, with a
  Bonferroni p-value ``(2K + 1) P(|Z| > z)``;
* the fit % of the wheel angles (estimation logs; held-out logs with the
  parameters held).

The verdict is ``"misfit"`` when any test's p-value is below
``ALPHA / (number of tests)`` (Bonferroni over every log, wheel and test, so an
exact model is called a misfit in at most :data:`ALPHA` of experiments), else
``"consistent"``. Held-out logs are tested as the estimation logs are, and
logged currents as the wheel angles are (their residual: the logged current
minus eq. (6) with the fitted wheel speeds, :mod:`.currents`; no quantisation
null, the current sensor's noise taken white).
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

from omni_toolbox.identify.residual_tests import (
    ALPHA,
    BAND_LAGS,
    LAGS,
    ResidualTest,
    _correlations,
    quantisation_mean,
    quantisation_null,
    residual_test,
)

__all__ = [
    "ALPHA",
    "BAND_LAGS",
    "LAGS",
    "Diagnostics",
    "ResidualTest",
    "diagnose",
    "quantisation_mean",
    "quantisation_null",
]

Array = npt.NDArray[np.float64]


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
                "consistent: no test rejects (residuals as white as the encoders' quantisation "
                "leaves them, uncorrelated with the inputs; "
                f"{len(self.tests)} series of a log, wheel and signal, family-wise level {ALPHA:g})"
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
    if reason.get("signal") == "current":
        where += " current"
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
    entries: Sequence[tuple[str, str, Array, Array] | tuple[str, str, Array, Array, str]],
    fit_percent: dict[str, float],
    validation_fit_percent: dict[str, float],
    quantisers: Sequence[tuple[Array, float] | None] | None = None,
) -> Diagnostics:
    """Test every log's residuals (module docstring).

    Parameters
    ----------
    entries : sequence of (name, role, residual, voltage[, quantity])
        Per log and signal: its name, ``"estimation"`` or ``"validation"``, the
        residual ``(N, n)`` (rad, or A for ``quantity="current"``) and the logged
        voltages ``(N, n)``; ``quantity`` defaults to ``"wheel_angle"``.
    quantisers : sequence of (signal, quantum) or None, optional
        Per log, for logged counts: the fitted wheel angles ``(N, n)`` and the
        count in rad, for the quantisation null of :func:`quantisation_null`.
    fit_percent, validation_fit_percent : dict
        Fit % per log name.
    """
    tests = []
    quantisers = list(quantisers) if quantisers is not None else [None] * len(entries)
    for entry, quantiser in zip(entries, quantisers, strict=True):
        name, role, residual, voltage, *rest = entry
        quantity = str(rest[0]) if rest else "wheel_angle"
        inputs = [_correlations(u, u, BAND_LAGS) for u in voltage.T]
        for wheel in range(residual.shape[1]):
            signal = None if quantiser is None else quantiser[0][:, wheel]
            quantum = None if quantiser is None else quantiser[1]
            column = residual[:, wheel]
            test = residual_test(
                name, role, wheel + 1, column, voltage, signal, quantum, inputs, quantity=quantity
            )
            tests.append(test)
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
                        "signal": test.quantity,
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
                            "signal": test.quantity,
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
