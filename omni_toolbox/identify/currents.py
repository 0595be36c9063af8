"""Logged wheel currents: the armature resistance (and the back-EMF) from eq. (6).

An ideal DC motor without inductance draws ``i = (u - K_b N omega) / R_a``. The
wheel speeds ``omega`` are the fitted model's (the output-error simulation of
each log, :mod:`.output_error`): smooth and free of encoder noise, so the
regressors carry no measurement error. With ``v = R_w omega`` the rim speed:

* default: the motion's damping group ``d = K_b N / R_w`` is the back-EMF, and
  one regression of ``i`` on ``u - d v`` gives ``a = 1/R_a``;
* ``viscous=True`` (``identify --friction viscous``): viscous rim friction
  ``c v`` damps the motion exactly as the back-EMF does, so the motion's group is
  ``d = K_b N / R_w + c / g``; the currents see the back-EMF alone. The
  regression of ``i`` on ``[u, -v]`` gives ``a = 1/R_a`` and ``b = kb / R_a``,
  hence ``kb = K_b N / R_w = b / a``, and ``c = g (d - kb)``.

Samples at the voltage limit are left out of the regression (the residuals are
formed everywhere, with the voltage clipped as the model clips it).

Uncertainty (a two-step estimator): the regression's own covariance is the
sandwich with the Bartlett long-run covariance of its scores (any colour in the
current noise), plus the share of the fitted model vector ``beta`` through the
simulated wheel speeds and ``d``, by the delta method (forward differences of
the whole regression in each fitted entry of ``beta``); the current noise is
taken independent of the encoders', so the two steps' scores are uncorrelated.
The initial velocities' share is left out (it decays within the first time
constant of each log).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import LogError
from omni_toolbox.identify.logs import Log
from omni_toolbox.identify.output_error import Fit, Simulation, _bartlett, _lag, simulate_logs
from omni_toolbox.params import RobotParams

__all__ = ["CurrentFit", "fit_currents"]

Array = npt.NDArray[np.float64]

_STEP = 1e-5


@dataclass(frozen=True)
class CurrentFit:
    """What the currents give.

    ``log_values`` is ``[ln(1/R_a)]`` or, with ``viscous``, ``[ln(1/R_a), ln(K_b N/R_w)]``;
    ``covariance`` its covariance (the fit's share included) and ``cross`` its
    covariance with the model vector ``beta`` (``(k, len(beta))``); ``residuals``
    per log ``(N, n)``, A: logged minus modelled current; ``coefficients`` ``a`` or
    ``[a, b]`` and ``damping`` the motion's ``d`` they were regressed with.
    """

    log_values: Array
    covariance: Array
    cross: Array
    residuals: tuple[Array, ...]
    viscous: bool
    coefficients: Array
    damping: float

    def residual(self, log: Log, robot: RobotParams, sim: Simulation) -> Array:
        """Logged minus modelled current of another log (a held-out one), ``(N, n)``, A."""
        assert log.current is not None
        regressor = _regressor(log, robot, sim, self.damping, self.viscous)
        return np.asarray(log.current - regressor @ self.coefficients)


def _regressor(
    log: Log, robot: RobotParams, sim: Simulation, damping: float, viscous: bool
) -> Array:
    """``(N, n, k)``: ``u - d v`` (k = 1) or ``[u, -v]`` (k = 2, viscous), ``u`` clipped."""
    rim = robot.wheel_radius * sim.wheel_speed
    applied = np.clip(log.voltage, -robot.voltage_limit, robot.voltage_limit)
    if viscous:
        return np.stack([applied, -rim], axis=-1)
    return (applied - damping * rim)[..., None]


def _regression(
    logs: Sequence[Log],
    robot: RobotParams,
    sims: Sequence[Simulation],
    damping: float,
    viscous: bool,
) -> tuple[Array, list[Array], list[Array], list[npt.NDArray[np.bool_]]]:
    """``(coefficients, regressors, currents, masks)``: ``a`` or ``[a, b]`` (module docstring)."""
    regressors, targets, masks = [], [], []
    for log, sim in zip(logs, sims, strict=True):
        assert log.current is not None
        regressors.append(_regressor(log, robot, sim, damping, viscous))
        targets.append(log.current)
        masks.append(np.abs(log.voltage) < 0.999 * robot.voltage_limit)
    x = np.concatenate([r[k] for r, k in zip(regressors, masks, strict=True)])
    y = np.concatenate([t[k] for t, k in zip(targets, masks, strict=True)])
    if x.shape[0] <= x.shape[1] or not np.any(x):
        raise LogError("the logged currents cannot be fitted: too few unsaturated samples")
    coefficients = np.linalg.lstsq(x, y, rcond=None)[0]
    return coefficients, regressors, targets, masks


def _logs_of(coefficients: Array, viscous: bool) -> Array:
    """``ln a`` (and ``ln(b/a)``), refusing a sign that no motor has."""
    a = float(coefficients[0])
    if a <= 0.0:
        raise LogError(
            f"the logged currents fall as the voltage rises (1/R_a = {a:.3g} 1/ohm): "
            "check the sign of the i_i columns"
        )
    if not viscous:
        return np.array([math.log(a)])
    b = float(coefficients[1])
    if b <= 0.0:
        raise LogError(
            f"the logged currents rise with the wheel speed (back-EMF {b / a:.3g} V s/m): "
            "check the sign of the i_i columns, or drop --friction viscous"
        )
    return np.array([math.log(a), math.log(b / a)])


def fit_currents(
    logs: Sequence[Log], robot: RobotParams, fit: Fit, *, viscous: bool = False
) -> CurrentFit:
    """The current regression on the fitted model's wheel speeds (module docstring)."""
    damping = math.exp(float(fit.beta[2]))
    coefficients, regressors, targets, masks = _regression(
        logs, robot, fit.simulations, damping, viscous
    )
    values = _logs_of(coefficients, viscous)
    residuals = [t - r @ coefficients for r, t in zip(regressors, targets, strict=True)]
    # The regression's own sandwich, with the long-run covariance of its scores.
    information = sum(
        np.einsum("kip,kiq,ki->pq", r, r, k.astype(float))
        for r, k in zip(regressors, masks, strict=True)
    )
    scores = [
        np.einsum("kip,ki->kp", r, np.where(k, e, 0.0))
        for r, e, k in zip(regressors, residuals, masks, strict=True)
    ]
    inverse = np.linalg.inv(information)
    own = inverse @ _bartlett(scores, _lag(residuals)) @ inverse
    # d(log values)/d(coefficients)
    if viscous:
        a, b = coefficients
        to_logs = np.array([[1.0 / a, 0.0], [-1.0 / a, 1.0 / b]])
    else:
        to_logs = np.array([[1.0 / float(coefficients[0])]])
    covariance = to_logs @ own @ to_logs.T
    # The fitted model vector's share: forward differences in each fitted entry.
    gradient = np.zeros((len(values), len(fit.beta)))
    for j in np.flatnonzero(np.asarray(fit.free)):
        beta = fit.beta.copy()
        beta[j] += _STEP
        sims = simulate_logs(logs, robot, beta, fit.initial_velocity)
        c, *_ = _regression(logs, robot, sims, math.exp(float(beta[2])), viscous)
        gradient[:, j] = (_logs_of(c, viscous) - values) / _STEP
    cross = gradient @ fit.covariance
    covariance = covariance + cross @ gradient.T
    return CurrentFit(
        log_values=values,
        covariance=covariance,
        cross=cross,
        residuals=tuple(residuals),
        viscous=viscous,
        coefficients=coefficients,
        damping=damping,
    )
