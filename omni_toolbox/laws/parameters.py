"""Law kinds, controller states and the law parameter vector ``p`` (order ``LAW_PARAMETERS``).

``p`` holds, per axis (``x, y, theta`` each), ``kp, kd, rho, phi, kp_pid, ki_pid,
kd_pid, lambda, k1_sta, k2_sta``, then the nominal model ``mass, inertia, body_radius,
force_gain, damping_gain, voltage_limit`` and ``sample_time``: the layout
:data:`omni_toolbox.signals.LAW_PARAMETER_LAYOUT`. The wheel layout (angles) is
structural and always baked in. ``force_gain = g K_t / (R_w R_a)`` and
``damping_gain = g^2 K_t K_b / (R_a R_w^2)`` are those of
:class:`~omni_toolbox.params.RobotParams`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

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
    "smc_lambda_default",
    "sta_gains_default",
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


_NOT_RECORDED: Final = ("lambda", "k1_sta", "k2_sta")
"""Gains of ``p`` the gains record does not hold: given to :func:`law_parameters` or defaulted."""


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


def sta_gains_default(gains: Gains) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Default super-twisting gains ``(k_1, k_2)`` per axis, Levant's rule.

    ``k_1 = 1.5 sqrt(L)``, ``k_2 = 1.1 L`` (Shtessel et al. 2014, sec. 4.3) for a
    perturbation whose rate is at most ``L``. The default takes ``L = rho omega_n``
    with ``omega_n = sqrt(K_p)``: the perturbation ``rho`` bounds, changing at most
    over the closed loop's time constant. Units (x, y; theta in rad):
    ``k_1`` m^(1/2)/s^(3/2), ``k_2`` m/s^3. A starting point, not a certificate.
    """
    rate = [
        rho * math.sqrt(kp) for rho, kp in zip(gains.column("rho"), gains.column("kp"), strict=True)
    ]
    return tuple(1.5 * math.sqrt(r) for r in rate), tuple(1.1 * r for r in rate)


def _axis_values(
    name: str, values: Sequence[float], *, positive: bool, unit: str
) -> tuple[float, ...]:
    numbers = tuple(float(v) for v in values)
    ok = len(numbers) == 3 and all(
        math.isfinite(v) and (v > 0 if positive else v >= 0) for v in numbers
    )
    if not ok:
        expected = "> 0" if positive else ">= 0"
        raise ParameterError(f"{name} must be 3 finite numbers {expected} ({unit}), got {values!r}")
    return numbers


def law_parameters(
    robot: RobotParams,
    gains: Gains,
    *,
    smc_lambda: Sequence[float] | None = None,
    sta_gains: tuple[Sequence[float], Sequence[float]] | None = None,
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
    sta_gains : (3 floats, 3 floats), optional
        Super-twisting ``(k_1, k_2)`` per axis, each >= 0; default :func:`sta_gains_default`.
    """
    lam = smc_lambda_default(gains) if smc_lambda is None else smc_lambda
    k1, k2 = sta_gains_default(gains) if sta_gains is None else sta_gains
    values: dict[str, object] = {n: gains.column(n) for n in GAIN_NAMES if n not in _NOT_RECORDED}
    values["lambda"] = _axis_values("smc_lambda", lam, positive=True, unit="1/s")
    values["k1_sta"] = _axis_values("sta_gains k_1", k1, positive=False, unit="m^(1/2)/s^(3/2)")
    values["k2_sta"] = _axis_values("sta_gains k_2", k2, positive=False, unit="m/s^3")
    values.update({n: getattr(robot, n) for n in MODEL_NAMES if n != "sample_time"})
    values["sample_time"] = gains.sample_time
    return LAW_PARAMETER_LAYOUT.pack(values)  # type: ignore[arg-type]
