"""The plants of an uncertainty box as the boundary-layer loop sees them: cells of ``(r, a)``.

For any wheel layout, eq. (9) has ``A_w(theta) = R(theta) A_b R(theta)^T`` and
``B_w(theta) = R(theta) B_b``, and the nominal allocation of eq. (35) gives
``B_w(theta) B_w^+(theta_k) = diag(r) R(theta - theta_k)`` exactly, with ``r_i =
beta_i / beta_hat_i`` (:func:`design.perturbation._scalars`): the wheel matrix cancels
(``B_b B_b^+ = I``) and ``x``, ``y`` share ``r``. The damping splits into a per-axis
part, ``a_xy`` (half the trace of the x-y block of ``-A_b``) and ``a_theta``, and a
residual ``E(theta) = A_w(theta) + diag(a)`` that turns with the heading
(:func:`layout_residual`); ``E = 0`` for a balanced layout
(:func:`omni_toolbox.model.has_balanced_layout`: three wheels 120 deg apart, four at
90 deg, ...), and the certificate carries it as a bounded disturbance otherwise.

**Correlated ranges, exactly.** ``r_i`` and ``a_i`` are monomials in the
uncertain parameters (mass, inertia, ``K_t`` with ``K_b``, ``R_a``, ``R_w``), so
``(log r, log a)`` is affine in ``(log p_1, ..., log p_k)``: the image of the box
is the **zonotope** ``Z = c + sum_j [lo_j, hi_j] g_j`` whose generators are the
images of each parameter alone at its two ends. :func:`plant_cells` checks the
affinity at every corner of the box (a model whose corners break it is refused;
the affinity itself rests on eq. (9), where every such entry is a monomial),
covers the bounding rectangle of ``Z`` with a grid of cells in ``(log r, log a)``
and keeps the cells that meet ``Z`` (separating-axis test for convex polygons:
the axes are the rectangle's two and the normals of the generators, exact).

Each cell is a centre plant ``(r_0, a_0)`` and the largest deviations over the
cell, ``delta_r = r_0 (e^{h_r} - 1)`` and ``delta_a = a_0 (e^{h_a} - 1)`` for
half-widths ``h`` in log (``e^h - 1 >= 1 - e^{-h}``). Every plant of the box lies
in some cell, and its ``|r - r_0| <= delta_r``, ``|a - a_0| <= delta_a`` there.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from design.perturbation import _scalars
from omni_toolbox import model
from omni_toolbox.exceptions import SpecError
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import RELATIVE_PARAMETERS, UncertaintySpec

__all__ = [
    "CELL_LOG_WIDTH",
    "MAX_CELLS",
    "Cells",
    "LayoutResidual",
    "layout_residual",
    "plant_cells",
]

Array = npt.NDArray[np.float64]

CELL_LOG_WIDTH = 0.02
"""Target width of a cell in ``log r`` and ``log a`` (about 2 %): the deviations it leaves
enter the certificate as disturbances, so narrower cells give tighter bounds."""

MAX_CELLS = 8
"""Most cells per side of the grid (the cost grows with their square)."""


@dataclass(frozen=True, slots=True)
class Cells:
    """Cells of one axis type (``"xy"`` or ``"theta"``): centres and deviations, each ``(C,)``."""

    ratio: Array
    """``r_0``: input-gain ratio of the cell's centre plant."""
    damping: Array
    """``a_0``: the centre plant's damping, 1/s."""
    ratio_deviation: Array
    """``delta_r``."""
    damping_deviation: Array
    """``delta_a``, 1/s."""
    nominal_damping: float
    """``a_hat``, the controller's damping of this axis, 1/s."""
    inverse_mass: float
    """Largest ``h`` over the box (1/kg or 1/(kg m^2)); corners are exact for a monomial."""
    grid: tuple[int, int]
    """Cells per side in ``log r`` and ``log a`` before the zonotope test."""

    @property
    def count(self) -> int:
        """Number of cells kept."""
        return int(self.ratio.size)


def _dampings(robot: RobotParams) -> Array:
    """``a`` per axis: the rotation-invariant part of ``-A_w``, ``(a_xy, a_xy, a_theta)``.

    ``A_w(theta) = R A_b R^T`` (eq. (9)); its x-y block is ``-a_xy I`` plus a part that
    turns with the heading (:func:`layout_residual`), zero for a balanced layout.
    """
    damping, _ = model.dynamics_matrices(robot, 0.0)
    planar = -0.5 * (damping[0, 0] + damping[1, 1])
    return np.array([planar, planar, -damping[2, 2]])


def _axis_values(robot: RobotParams) -> Array:
    """``[[log r, log a] for x, y, theta]`` of one robot against the nominal of ``robot``."""
    _, beta, _ = _scalars(robot)
    return np.stack([np.log(beta), np.log(_dampings(robot))], axis=-1)  # (3, 2)


def _residual(robot: RobotParams) -> Array:
    """Entrywise bound over every heading of ``E(theta) = A_w(theta) + diag(a)`` (3, 3).

    With ``S`` the x-y block of ``A_b = A_w(0)``: ``R S R^T - (tr S / 2) I`` is the skew
    part ``w J`` (it commutes with ``R``) plus ``R D R^T`` with ``D`` symmetric and
    traceless, whose entries stay within ``hypot((S_xx - S_yy)/2, (S_xy + S_yx)/2)``;
    the x-y/theta entries are ``R A_b[:2, 2]`` and ``A_b[2, :2] R^T``, within the norms
    of those vectors; ``E_theta,theta = 0``.
    """
    damping, _ = model.dynamics_matrices(robot, 0.0)
    block = damping[:2, :2]
    deviatoric = math.hypot(0.5 * (block[0, 0] - block[1, 1]), 0.5 * (block[0, 1] + block[1, 0]))
    skew = abs(0.5 * (block[1, 0] - block[0, 1]))
    column = float(np.hypot(*damping[:2, 2]))
    row = float(np.hypot(*damping[2, :2]))
    return np.array(
        [
            [deviatoric, deviatoric + skew, column],
            [deviatoric + skew, deviatoric, column],
            [row, row, 0.0],
        ]
    )


@dataclass(frozen=True, slots=True)
class LayoutResidual:
    """What of ``A_w`` the per-axis cells leave out (module docstring), (3, 3) each."""

    plant: Array
    """Bound of ``|E_ij(theta)|`` over every heading and every plant of the box, 1/s."""
    nominal: Array
    """The same for the controller's nominal ``A_w`` (eq. (35) compensates with it), 1/s."""


def layout_residual(robot: RobotParams, uncertainty: UncertaintySpec) -> LayoutResidual:
    """:class:`LayoutResidual` of the box: entries are monomials, so their maxima are at corners."""
    corners = np.max([_residual(c) for c in uncertainty.corners(robot)], axis=0)
    return LayoutResidual(plant=corners, nominal=_residual(robot))


def plant_cells(
    robot: RobotParams,
    uncertainty: UncertaintySpec,
    *,
    cell_width: float = CELL_LOG_WIDTH,
    max_side: int = MAX_CELLS,
) -> tuple[Cells, Cells]:
    """The cells of the ``xy`` and ``theta`` axes (module docstring), at most ``max_side``
    per side of the grid."""
    nominal = _axis_values(robot)
    active = [name for name in RELATIVE_PARAMETERS if getattr(uncertainty, name) > 0.0]
    low = [_axis_values(uncertainty.perturb(robot, {name: -1.0})) - nominal for name in active]
    high = [_axis_values(uncertainty.perturb(robot, {name: 1.0})) - nominal for name in active]
    _check_monomial(robot, uncertainty, active, nominal, low, high)
    _, beta_hat, _ = _scalars(robot)
    log_ratio_hat = np.log(beta_hat)
    inverse = np.max(
        [_scalars(c)[2] for c in uncertainty.corners(robot)], axis=0
    )  # h at the corners
    damping_nominal = _dampings(robot)
    result = []
    for axis in (0, 2):
        centre = nominal[axis] + sum(
            (0.5 * (lo[axis] + hi[axis]) for lo, hi in zip(low, high, strict=True)),
            start=np.zeros(2),
        )
        centre = centre - np.array([log_ratio_hat[axis], 0.0])  # log r = log beta - log beta_hat
        generators = np.array([0.5 * (h[axis] - lo[axis]) for lo, h in zip(low, high, strict=True)])
        damping_hat = float(damping_nominal[axis])
        result.append(
            _grid(
                centre,
                generators.reshape(-1, 2),
                (cell_width, max_side),
                damping_hat,
                float(inverse[axis]),
            )
        )
    return result[0], result[1]


def _check_monomial(
    robot: RobotParams,
    uncertainty: UncertaintySpec,
    active: list[str],
    nominal: Array,
    low: list[Array],
    high: list[Array],
) -> None:
    """Refuse a model whose ``(log r, log a)`` is not affine in the log parameters."""
    for signs in itertools.product((-1.0, 1.0), repeat=len(active)):
        corner = _axis_values(uncertainty.perturb(robot, dict(zip(active, signs, strict=True))))
        predicted = nominal + sum(
            (hi if sign > 0 else lo for sign, lo, hi in zip(signs, low, high, strict=True)),
            start=np.zeros_like(nominal),
        )
        if not np.allclose(corner, predicted, rtol=0.0, atol=1e-9):
            raise SpecError(
                "the plant's input gain and damping are not monomials in the uncertain "
                "parameters: the sampled certificate cannot cover this box"
            )


def _grid(
    centre: Array,
    generators: Array,
    size: tuple[float, int],
    nominal_damping: float,
    inverse: float,
) -> Cells:
    """Cells of the bounding rectangle of the zonotope that meet it (module docstring);
    ``size`` is the target cell width in log and the most cells per side."""
    width, most = size
    half = np.sum(np.abs(generators), axis=0)  # (2,)
    sides = [max(1, min(most, math.ceil(2.0 * h / width))) for h in half]
    edges = [np.linspace(-h, h, n + 1) for h, n in zip(half, sides, strict=True)]
    mids = [0.5 * (e[1:] + e[:-1]) for e in edges]
    cell_half = np.array([h / n for h, n in zip(half, sides, strict=True)])
    offsets = np.array(list(itertools.product(mids[0], mids[1])))  # (C, 2), from the centre
    keep = _meets_zonotope(offsets, cell_half, generators)
    offsets = offsets[np.flatnonzero(keep)]
    log_ratio = centre[0] + offsets[:, 0]
    log_damping = centre[1] + offsets[:, 1]
    ratio, damping = np.exp(log_ratio), np.exp(log_damping)
    return Cells(
        ratio=ratio,
        damping=damping,
        ratio_deviation=ratio * math.expm1(float(cell_half[0])),
        damping_deviation=damping * math.expm1(float(cell_half[1])),
        nominal_damping=nominal_damping,
        inverse_mass=inverse,
        grid=(sides[0], sides[1]),
    )


def _meets_zonotope(offsets: Array, cell_half: Array, generators: Array) -> Array:
    """Which rectangles ``offset +- cell_half`` meet the zonotope ``sum [-1, 1] g_j`` at 0."""
    normals = [np.array([1.0, 0.0]), np.array([0.0, 1.0])]
    normals += [np.array([-g[1], g[0]]) for g in generators if np.hypot(*g) > 0.0]
    keep = np.ones(len(offsets), dtype=bool)
    for normal in normals:
        reach = float(np.sum(np.abs(generators @ normal)))
        centre = offsets @ normal
        cell = float(np.sum(np.abs(cell_half * normal)))
        # Slack of round-off: a rectangle that touches the zonotope is kept.
        keep &= np.abs(centre) <= reach + cell + 1e-12
    return keep
