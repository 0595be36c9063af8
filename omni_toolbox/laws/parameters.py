"""Law kinds, controller states and the law parameter vector ``p`` (order ``LAW_PARAMETERS``).

``p`` holds, per axis (``x, y, theta`` each), ``kp, kd, rho, phi, kp_pid, ki_pid,
kd_pid, lambda``, then the nominal model ``mass, inertia, body_radius,
force_gain, damping_gain, voltage_limit`` and ``sample_time``: the layout
:data:`omni_toolbox.signals.LAW_PARAMETER_LAYOUT`. The wheel layout (angles) is
structural and always baked in. ``force_gain = g K_t / (R_w R_a)`` and
``damping_gain = g^2 K_t K_b / (R_a R_w^2)`` are those of
:class:`~omni_toolbox.params.RobotParams`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from omni_toolbox.controllers import ControllerName, controller, names
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.signals import (
    LAW_GAIN_NAMES,
    LAW_MODEL_NAMES,
    LAW_PARAMETER_LAYOUT,
    controller_state_layout,
)

__all__ = [
    "GAIN_NAMES",
    "LAW_KINDS",
    "LAW_PARAMETERS",
    "MODEL_NAMES",
    "LawKind",
    "check_kind",
    "law_parameters",
    "levant_gains",
    "smc_lambda_default",
    "sta_gains",
    "state_names",
    "state_size",
]

LawKind = ControllerName
"""A law's name: a controller of :data:`omni_toolbox.controllers.CONTROLLERS`."""

LAW_KINDS: Final = names()
"""Every law, in registry order."""

GAIN_NAMES: Final = LAW_GAIN_NAMES
"""Per-axis gains in ``p``, each repeated for ``x, y, theta``."""

MODEL_NAMES: Final = LAW_MODEL_NAMES
"""Nominal model constants and the sample period in ``p``, after the gains."""

LAW_PARAMETERS: Final = LAW_PARAMETER_LAYOUT.elements
"""The order of the parameter vector ``p`` of ``parametric_law_function``."""


def check_kind(kind: str) -> None:
    """Raise :class:`ParameterError` unless ``kind`` is one of :data:`LAW_KINDS`."""
    controller(kind)


def state_names(kind: LawKind) -> tuple[str, ...]:
    """Names of the controller state ``x`` of law ``kind``.

    ismc ``[int_e_x, int_e_y, int_e_theta, s0_x, s0_y, s0_theta]`` with
    ``s0 = K_d e(0) + e'(0)`` the stored initial error terms of eq. (49); pid
    ``[int_e_x, int_e_y, int_e_theta]``; smc none; sta the ISMC's six and
    ``[v_x, v_y, v_theta]``, the super-twisting integral
    (:func:`omni_toolbox.signals.controller_state_layout`, from the registry).
    """
    return controller_state_layout(kind).elements


def state_size(kind: LawKind) -> int:
    """Size of the controller state ``x`` of law ``kind``."""
    return len(state_names(kind))


def smc_lambda_default(gains: Gains) -> tuple[float, float, float]:
    """Default classical-SMC surface slope: ``lambda = sqrt(K_p)`` (= omega_n of the PD), 1/s."""
    return tuple(math.sqrt(k) for k in gains.column("kp"))  # type: ignore[return-value]


def levant_gains(rho: Any, kp: Any) -> tuple[Any, Any]:
    """Super-twisting gains ``(k_1, k_2)`` of one axis by Levant's rule, from ``rho`` and ``K_p``.

    ``k_1 = 1.5 sqrt(L)``, ``k_2 = 1.1 L`` (Y. Shtessel et al., *Sliding Mode Control
    and Observation*, 2014, sec. 4.3) for a perturbation whose rate is at most ``L``,
    with ``L = rho omega_n``, ``omega_n = sqrt(K_p)``: the perturbation ``rho`` bounds
    (eq. (51)), changing over the closed loop's time constant. Units (x, y; theta in
    rad): ``k_1`` m^(1/2)/s^(3/2), ``k_2`` m/s^3. Floats or CasADi SX alike (the law
    builds them from ``p`` with this function). A rule, not a certificate.
    """
    rate = rho * kp**0.5
    return 1.5 * rate**0.5, 1.1 * rate


def sta_gains(gains: Gains) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """``(k_1, k_2)`` per axis (x, y, theta) that the super-twisting law uses with ``gains``."""
    pairs = [
        levant_gains(r, k) for r, k in zip(gains.column("rho"), gains.column("kp"), strict=True)
    ]
    k1, k2 = (tuple(float(pair[i]) for pair in pairs) for i in (0, 1))
    return k1, k2  # type: ignore[return-value]


def law_parameters(
    robot: RobotParams,
    gains: Gains,
    *,
    smc_lambda: Sequence[float] | None = None,
) -> npt.NDArray[np.float64]:
    """The parameter vector ``p`` in the order :data:`LAW_PARAMETERS`.

    Parameters
    ----------
    robot : RobotParams
        The **nominal** robot the controller believes in.
    gains : Gains
        Gains and sample time.
    smc_lambda : sequence of 3 floats, optional
        Classical-SMC slope per axis, 1/s; default :func:`smc_lambda_default`.
    """
    lam = smc_lambda_default(gains) if smc_lambda is None else tuple(float(v) for v in smc_lambda)
    if len(lam) != 3 or not all(math.isfinite(v) and v > 0 for v in lam):
        raise ParameterError(f"smc_lambda must be 3 finite numbers > 0 (1/s), got {lam!r}")
    values: dict[str, object] = {n: gains.column(n) for n in GAIN_NAMES if n != "lambda"}
    values["lambda"] = lam
    values.update({n: getattr(robot, n) for n in MODEL_NAMES if n != "sample_time"})
    values["sample_time"] = gains.sample_time
    return LAW_PARAMETER_LAYOUT.pack(values)  # type: ignore[arg-type]
