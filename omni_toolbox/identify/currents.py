"""Logged wheel currents: the armature resistance from the motor equation, eq. (6).

An ideal DC motor without inductance draws ``i = (u - K_b N omega) / R_a``. With
the back-EMF per rim speed ``kb = K_b N / R_w`` already identified from the
motion, ``K_b N omega = kb v`` (``v`` the rim speed), so one regression of
``i`` on ``u - kb v`` gives ``1/R_a``; it is the extra equation that separates
``K_t`` from ``R_a`` (:mod:`omni_toolbox.identify.physical`). Samples at
the voltage limit are left out; the variance is the least-squares one,
``sigma^2 / sum x^2``, over the samples of every log.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from omni_toolbox.exceptions import LogError
from omni_toolbox.identify.equation_error import body_motion
from omni_toolbox.identify.logs import Log
from omni_toolbox.params import RobotParams

__all__ = ["current_group"]


def current_group(
    logs: Sequence[Log], robot: RobotParams, *, back_emf: float
) -> tuple[float, float]:
    """``(ln(1/R_a), its variance)`` from the logged currents of every log."""
    regressor, target = [], []
    for log in logs:
        assert log.current is not None
        rim, _, _ = body_motion(log, robot)
        keep = np.abs(log.voltage) < 0.999 * robot.voltage_limit
        regressor.append((log.voltage - back_emf * rim)[keep])
        target.append(log.current[keep])
    x, y = np.concatenate(regressor), np.concatenate(target)
    power = float(x @ x)
    if power == 0.0:
        raise LogError("the logged currents cannot be fitted: no unsaturated samples")
    slope = float(x @ y) / power
    if slope <= 0.0:
        raise LogError(
            f"the logged currents fall as the voltage rises (1/R_a = {slope:.3g} 1/ohm): "
            "check the sign of the i_i columns"
        )
    residual = y - slope * x
    variance = float(residual @ residual) / max(len(y) - 1, 1) / power
    return math.log(slope), variance / slope**2
