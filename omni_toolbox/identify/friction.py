"""Rim friction from a fit: Coulomb per wheel, its model's width, viscous from the currents."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from omni_toolbox.identify._plant import COULOMB_START
from omni_toolbox.identify.currents import CurrentFit
from omni_toolbox.identify.output_error import Fit
from omni_toolbox.identify.physical import FIXABLE, Physical
from omni_toolbox.params import RobotParams

__all__ = [
    "coulomb_friction",
    "friction_speed_interval",
    "groups_with_currents",
    "has_friction",
    "viscous_friction",
]

Array = npt.NDArray[np.float64]

_Z95 = 1.959963984540054


def groups_with_currents(
    fit: Fit, found: CurrentFit, free_groups: list[bool]
) -> tuple[Array, Array, list[bool]]:
    """The groups for :func:`solve_physical` with ``ln(1/R_a)`` (and, viscous, ``ln kb``)
    from the currents, with their covariance (the currents' cross terms included)."""
    groups = np.append(fit.beta[:3], found.log_values[0])
    cov = np.zeros((4, 4))
    cov[:3, :3] = fit.covariance[:3, :3]
    cov[3, 3] = found.covariance[0, 0]
    cov[3, :3] = cov[:3, 3] = found.cross[0, :3]
    if found.viscous:  # the back-EMF group comes from the currents, not the motion
        groups[2] = found.log_values[1]
        cov[2, :2] = cov[:2, 2] = found.cross[1, :2]
        cov[2, 2] = found.covariance[1, 1]
        cov[2, 3] = cov[3, 2] = found.covariance[0, 1]
        free_groups = [free_groups[0], free_groups[1], True]
    return groups, cov, [*free_groups, True]


def viscous_friction(
    fit: Fit, found: CurrentFit, physical: Physical, groups: Array, cov: Array
) -> dict[str, Any]:
    """Viscous rim friction ``c = g (d - kb)``: per rim speed, in volts and (mass known) N s/m.

    Delta method over ``z = [ln(g/M_t), ln(g L/I_z), ln d, ln kb, ln(1/R_a)]`` (``d`` the
    motion's damping group, ``kb`` the currents' back-EMF), with the mass from the groups.
    """
    d, kb = math.exp(float(fit.beta[2])), math.exp(float(groups[2]))
    joint = np.zeros((5, 5))
    order = [0, 1, 3, 4]  # where groups [g/M, gL/I, kb, 1/R_a] sit in z
    joint[np.ix_(order, order)] = cov
    joint[2, 2] = fit.covariance[2, 2]
    joint[2, :2] = joint[:2, 2] = fit.covariance[2, :2]
    joint[2, 3] = joint[3, 2] = found.cross[1, 2]
    joint[2, 4] = joint[4, 2] = found.cross[0, 2]
    volts = d - kb
    grad_v = np.array([0.0, 0.0, d, -kb, 0.0])
    sigma_v = math.sqrt(max(float(grad_v @ joint @ grad_v), 0.0))
    result: dict[str, Any] = {
        "voltage_per_rim_speed": volts,
        "voltage_per_rim_speed_ci95": [volts - _Z95 * sigma_v, volts + _Z95 * sigma_v],
        "unit_voltage": "V s/m",
        "value": None,
        "ci95": None,
        "unit": "N s/m",
    }
    m = FIXABLE.index("mass")
    if physical.identifiable[m]:
        mass = physical.value("mass")
        gain = math.exp(float(fit.beta[0])) * mass
        c = gain * volts
        s_m = physical.sensitivity[m]  # d ln M / d [g/M, gL/I, kb, 1/R_a]
        grad = np.array(
            [c * (1 + s_m[0]), c * s_m[1], gain * d, c * s_m[2] - gain * kb, c * s_m[3]]
        )
        sigma = math.sqrt(max(float(grad @ joint @ grad), 0.0))
        result.update(value=c, ci95=[c - _Z95 * sigma, c + _Z95 * sigma])
    return result


def has_friction(fit: Fit, n: int) -> bool:
    """Whether some wheel's Coulomb friction is significantly nonzero (beyond its 95 % interval)."""
    for i in range(n):
        k = COULOMB_START + i
        if abs(fit.beta[k]) > _Z95 * math.sqrt(max(float(fit.covariance[k, k]), 0.0)):
            return True
    return False


def friction_speed_interval(fit: Fit) -> tuple[float, float, float]:
    """The Coulomb model's rim speed (m/s) with its 95 % interval (log-normal)."""
    k = COULOMB_START - 1
    sigma = math.sqrt(max(float(fit.covariance[k, k]), 0.0))
    value = float(fit.beta[k])
    return math.exp(value), math.exp(value - _Z95 * sigma), math.exp(value + _Z95 * sigma)


def coulomb_friction(
    fit: Fit, physical: Physical, robot: RobotParams, free_groups: Sequence[bool]
) -> tuple[tuple[tuple[float, float, float], ...], tuple[tuple[float, float, float] | None, ...]]:
    """Coulomb friction per wheel: volts ``e_i`` and, where the mass is known, newtons ``e_i g``."""
    n = robot.n_wheels
    volts = []
    forces: list[tuple[float, float, float] | None] = []
    mass_known = physical.identifiable[FIXABLE.index("mass")]
    # d ln(M_t) / d beta: through the groups the physical solve used.
    d_mass = np.zeros(len(fit.beta))
    d_mass[:3] = physical.sensitivity[FIXABLE.index("mass"), :3]
    for i in range(n):
        k = COULOMB_START + i
        e = float(fit.beta[k])
        sigma = math.sqrt(max(float(fit.covariance[k, k]), 0.0))
        volts.append((e, e - _Z95 * sigma, e + _Z95 * sigma))
        if not mass_known:
            forces.append(None)
            continue
        g = math.exp(fit.beta[0]) * robot.mass  # force gain g = (g/M_t) M_t, N/V
        gradient = e * g * d_mass
        gradient[0] += e * g  # d(e g)/d ln(g/M_t)
        gradient[k] += g
        sigma_f = math.sqrt(max(float(gradient @ fit.covariance @ gradient), 0.0))
        forces.append((e * g, e * g - _Z95 * sigma_f, e * g + _Z95 * sigma_f))
    return tuple(volts), tuple(forces)
