"""Logged wheel currents: the armature resistance from the motor equation, eq. (6).

An ideal DC motor without inductance draws ``i = (u - K_b N omega) / R_a``. With
the back-EMF per rim speed ``kb = K_b N / R_w`` already identified from the
motion, ``K_b N omega = kb v`` (``v`` the rim speed), so one regression of
``i`` on ``u - kb v`` gives ``1/R_a``; it is the extra equation that separates
``K_t`` from ``R_a`` (:mod:`omni_toolbox.identify.physical`). Samples at
the voltage limit are left out. The rim speed is smoothed over a window, so the
regression errors are correlated over it: the slope's variance is the Bartlett
(Newey-West) long-run variance of its scores over twice the window (the textbook
``sigma^2 / sum x^2`` covered ``R_a`` in 21 % of 19 experiments), and the caller
adds the share of the fitted back-EMF group's uncertainty (delta method).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from omni_toolbox.exceptions import LogError
from omni_toolbox.identify.equation_error import _window, body_motion
from omni_toolbox.identify.logs import Log
from omni_toolbox.params import RobotParams

__all__ = ["current_group"]


def current_group(
    logs: Sequence[Log], robot: RobotParams, *, back_emf: float
) -> tuple[float, float]:
    """``(ln(1/R_a), its variance)`` from the logged currents of every log."""
    regressor, target, masks = [], [], []
    for log in logs:
        assert log.current is not None
        rim, _, _ = body_motion(log, robot)
        keep = np.abs(log.voltage) < 0.999 * robot.voltage_limit
        regressor.append(log.voltage - back_emf * rim)
        target.append(log.current)
        masks.append(keep)
    x = np.concatenate([r[k] for r, k in zip(regressor, masks, strict=True)])
    y = np.concatenate([t[k] for t, k in zip(target, masks, strict=True)])
    power = float(x @ x)
    if power == 0.0:
        raise LogError("the logged currents cannot be fitted: no unsaturated samples")
    slope = float(x @ y) / power
    if slope <= 0.0:
        raise LogError(
            f"the logged currents fall as the voltage rises (1/R_a = {slope:.3g} 1/ohm): "
            "check the sign of the i_i columns"
        )
    # The rim speed is smoothed over a window, so the regression errors are correlated over
    # it: the variance is the Bartlett (Newey-West) long-run one over twice that window.
    lag = 2 * max(_window(log) for log in logs)
    long_run = 0.0
    for r, t, k in zip(regressor, target, masks, strict=True):
        score = np.where(k, r * (t - slope * r), 0.0)  # (N, n), zero where left out
        total = np.vstack([np.zeros((1, score.shape[1])), np.cumsum(score, axis=0)])
        width = min(lag + 1, score.shape[0])
        windows = total[width:] - total[:-width]
        long_run += float(np.sum(windows**2)) * score.shape[0] / (windows.shape[0] * width)
    variance = long_run / power**2
    return math.log(slope), variance / slope**2
