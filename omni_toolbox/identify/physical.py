"""From the identified groups to physical parameters: what the logs determine, and how well.

With the geometry known (``L``, ``R_w``, the wheel angles, the gear ratio ``N``),
eq. (9) seen from voltages and wheel motion depends on the parameters only
through three groups (derived below; not in the paper), in logs:

.. math::

    \\ln(g/M_t)   &= \\ln K_t - \\ln R_a - \\ln M_t + \\ln(N/R_w) \\\\
    \\ln(g L/I_z) &= \\ln K_t - \\ln R_a - \\ln I_z + \\ln(N L/R_w) \\\\
    \\ln(K_b N/R_w) &= \\ln K_b + \\ln(N/R_w)

with ``g = K_t N/(R_a R_w)``; logged currents add ``ln(1/R_a)`` (eq. (6)).
Each ``--fix`` adds one equation ``ln p = ln value``. The ideal-motor
assumption ``K_b = K_t`` (SI units) adds ``ln K_t - ln K_b = 0``, and it is
taken only where it completes the set (every parameter then follows): alone
it would only copy ``K_b`` into ``K_t`` and leave mass, inertia and ``R_a``
open. A parameter is identifiable when its unit vector lies in the row space
of these equations. The log-parameters then follow by weighted least
squares (weights: the groups' inverse covariance), the fixes and the
assumption as hard constraints; directions the equations leave open are set
to the ``--robot`` guess, so the written robot has exactly the fitted groups.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt
from scipy.linalg import null_space

from omni_toolbox.exceptions import ParameterError
from omni_toolbox.params import RobotParams

__all__ = ["FIXABLE", "FIX_RANGES", "GROUPS", "Physical", "solve_physical"]

Array = npt.NDArray[np.float64]

FIXABLE: Final = (
    "mass",
    "inertia",
    "torque_constant",
    "back_emf_constant",
    "armature_resistance",
)
"""The physical parameters the fit determines, in this order (``--fix`` names)."""

FIX_RANGES: Final = {
    "mass": (1e-3, 1e4, "kg"),
    "inertia": (1e-7, 1e4, "kg m^2"),
    "torque_constant": (1e-5, 1e2, "N m/A"),
    "back_emf_constant": (1e-5, 1e2, "V s/rad"),
    "armature_resistance": (1e-4, 1e4, "ohm"),
}
"""What ``--fix`` accepts, SI: far wider than any wheeled robot, so a value outside is a typo
or a unit slip (``mass=1e-300``), which would otherwise pass through the fit to nonsense."""

GROUPS: Final = (
    ("force_gain_over_mass", "(m/s^2)/V", "g/M_t = K_t N/(R_a R_w M_t)"),
    ("force_gain_arm_over_inertia", "(rad/s^2)/V", "g L/I_z = K_t N L/(R_a R_w I_z)"),
    ("back_emf_per_rim_speed", "V s/m", "K_b N/R_w"),
)
"""Name, unit and definition of each identified group, in the fit's order."""

_TOLERANCE = 1e-9
_Z95 = 1.959963984540054


@dataclass(frozen=True)
class Physical:
    """Physical parameters from the groups.

    ``log_value`` and ``log_covariance`` are over :data:`FIXABLE` (natural
    logs); ``identifiable`` flags each; ``sensitivity`` is ``d log_value /
    d groups`` (5 x number of group rows) for propagating further;
    ``assumed_equal_constants`` whether ``K_b = K_t`` was used; ``overdetermined``
    whether the fixes and the data disagree in more equations than unknowns.
    """

    log_value: Array
    log_covariance: Array
    identifiable: tuple[bool, ...]
    sensitivity: Array
    assumed_equal_constants: bool
    overdetermined: bool

    def value(self, name: str) -> float:
        """The parameter ``name`` (SI)."""
        return float(np.exp(self.log_value[FIXABLE.index(name)]))

    def ci95(self, name: str) -> tuple[float, float] | None:
        """The 95 % interval ``exp(ln p +- 1.96 sigma)``, or None when not identifiable."""
        j = FIXABLE.index(name)
        if not self.identifiable[j]:
            return None
        sigma = math.sqrt(max(float(self.log_covariance[j, j]), 0.0))
        return (
            float(np.exp(self.log_value[j] - _Z95 * sigma)),
            float(np.exp(self.log_value[j] + _Z95 * sigma)),
        )


def _group_rows(*, currents: bool) -> Array:
    """``A`` of :func:`group_equations`: it does not depend on the robot."""
    rows = [
        [-1.0, 0.0, 1.0, 0.0, -1.0],
        [0.0, -1.0, 1.0, 0.0, -1.0],
        [0.0, 0.0, 0.0, 1.0, 0.0],
    ]
    if currents:
        rows.append([0.0, 0.0, 0.0, 0.0, -1.0])
    return np.array(rows)


def group_equations(robot: RobotParams, *, currents: bool) -> tuple[Array, Array]:
    """``A, b`` with ``groups = A ln(p) + b`` (module docstring), ``p`` over :data:`FIXABLE`."""
    n_g, r_w, arm = robot.gear_ratio, robot.wheel_radius, robot.body_radius
    offsets = [math.log(n_g / r_w), math.log(n_g * arm / r_w), math.log(n_g / r_w)]
    if currents:
        offsets.append(0.0)
    return _group_rows(currents=currents), np.array(offsets)


def _determined(rows: Array) -> Array:
    """Which unknowns the equations ``rows`` determine (unit vector in their row space)."""
    if rows.size == 0:
        return np.zeros(len(FIXABLE), dtype=bool)
    basis = null_space(rows)
    if basis.size == 0:
        return np.ones(len(FIXABLE), dtype=bool)
    return np.all(np.abs(basis) < 1e-8, axis=1)


def check_fixes(fixes: Mapping[str, float]) -> dict[str, float]:
    """``--fix`` values checked: a known name and a finite value > 0."""
    checked = {}
    for name, value in fixes.items():
        if name not in FIXABLE:
            raise ParameterError(
                f"--fix {name}: unknown parameter; expected one of {', '.join(FIXABLE)}"
            )
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not (math.isfinite(value) and value > 0.0)
        ):
            raise ParameterError(f"--fix {name}={value!r}: expected a finite number > 0 (SI)")
        low, high, unit = FIX_RANGES[name]
        if not low <= value <= high:
            raise ParameterError(
                f"--fix {name}={value:g}: expected {low:g} to {high:g} {unit} (SI units)"
            )
        checked[name] = float(value)
    return checked


def equal_constants_applies(fixes: Mapping[str, float], *, currents: bool) -> bool:
    """Whether ``K_b = K_t`` is taken: only where it makes every parameter identifiable."""
    a = _group_rows(currents=currents)
    fix_rows = np.array([np.eye(len(FIXABLE))[FIXABLE.index(n)] for n in fixes]).reshape(-1, 5)
    base = np.vstack([a, fix_rows])
    if np.all(_determined(base)):
        return False
    assume = np.array([[0.0, 0.0, 1.0, -1.0, 0.0]])
    return bool(np.all(_determined(np.vstack([base, assume]))))


def pinned_groups(
    robot: RobotParams, fixes: Mapping[str, float], *, assume: bool
) -> dict[int, float]:
    """Groups of the fit that the fixes (and the assumption) alone determine: index -> ln value."""
    a, b = group_equations(robot, currents=False)
    eye = np.eye(len(FIXABLE))
    rows = [eye[FIXABLE.index(n)] for n in fixes]
    values = [math.log(v) for v in fixes.values()]
    if assume:
        rows.append(np.array([0.0, 0.0, 1.0, -1.0, 0.0]))
        values.append(0.0)
    if not rows:
        return {}
    c, d = np.array(rows), np.array(values)
    pinned = {}
    for g in range(a.shape[0]):
        coefficients, *_ = np.linalg.lstsq(c.T, a[g], rcond=None)
        if np.allclose(c.T @ coefficients, a[g], atol=1e-9):
            pinned[g] = float(coefficients @ d + b[g])
    return pinned


def solve_physical(
    robot: RobotParams,
    groups: Array,
    covariance: Array,
    *,
    fixes: Mapping[str, float],
    currents: bool,
    free: Sequence[bool],
) -> Physical:
    """Physical log-parameters from the group logs ``groups`` and their covariance.

    ``groups`` holds the three group logs (and ``ln(1/R_a)`` with ``currents``);
    ``free`` marks the groups that were estimated (the others are pinned by the
    fixes and carry no information of their own).
    """
    a, b = group_equations(robot, currents=currents)
    keep = np.asarray(free, dtype=bool)
    a, b, groups, covariance = a[keep], b[keep], groups[keep], covariance[np.ix_(keep, keep)]
    eye = np.eye(len(FIXABLE))
    assume = equal_constants_applies(fixes, currents=currents)
    c_rows = [eye[FIXABLE.index(n)] for n in fixes]
    d = [math.log(v) for v in fixes.values()]
    if assume:
        c_rows.append(np.array([0.0, 0.0, 1.0, -1.0, 0.0]))
        d.append(0.0)
    guess = np.log([float(getattr(robot, name)) for name in FIXABLE])
    if c_rows:
        c = np.array(c_rows)
        z_p = np.linalg.lstsq(c, np.array(d), rcond=None)[0]
        basis = null_space(c)
    else:
        c = np.zeros((0, len(FIXABLE)))
        z_p = np.zeros(len(FIXABLE))
        basis = eye
    identifiable = _determined(np.vstack([a, c]))
    # Weighted least squares over the free directions w: z = z_p + basis w.
    scale = np.sqrt(np.maximum(np.diag(covariance), 1e-300))
    correlation = covariance / np.outer(scale, scale)
    weight = np.linalg.cholesky(np.linalg.pinv(correlation) + 1e-12 * np.eye(len(scale))).T
    weight = weight / scale[None, :]
    m = weight @ a @ basis
    pseudo = np.linalg.pinv(m, rcond=1e-10)
    residual = weight @ (groups - b - a @ z_p)
    w_guess = basis.T @ (guess - z_p)
    projector = np.eye(basis.shape[1]) - pseudo @ m
    w = pseudo @ residual + projector @ w_guess
    z = z_p + basis @ w
    sensitivity_kept = basis @ pseudo @ weight  # d z / d groups (kept rows)
    sensitivity = np.zeros((len(FIXABLE), len(keep)))
    sensitivity[:, keep] = sensitivity_kept
    z_cov = sensitivity_kept @ covariance @ sensitivity_kept.T
    overdetermined = m.shape[0] > np.linalg.matrix_rank(m)
    return Physical(
        log_value=z,
        log_covariance=z_cov,
        identifiable=tuple(bool(flag) for flag in identifiable),
        sensitivity=sensitivity,
        assumed_equal_constants=assume,
        overdetermined=bool(overdetermined and np.linalg.norm(m @ w - residual) > 1e-6),
    )
