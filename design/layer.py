"""A tighter ``delta`` for the ISMC that stays inside its boundary layer (``bound="layer"``).

:mod:`design.perturbation` bounds ``d`` over the whole voltage range, since
``d`` depends on ``U`` (multiplicative uncertainty). Inside the layer,
``|s| < Phi``, the law of eq. (52) is linear: with ``e(0) = e'(0) = 0``
(so ``s(0) = 0``) it is the PID ``U = -(K_p' e + K_d' e' + K_i' int e)`` of
``AxisGains.equivalent_pid``, whose gains depend only on
``rho / Phi = kappa / T_s``. For a symmetric three-wheel robot (``A_w``
diagonal and constant, eq. (9)) each axis of the real closed loop is then
linear, with ``r = beta/beta_hat`` the input-gain ratio and ``alpha`` the
real damping coefficient (:mod:`design.perturbation`):

.. math::

    e'' = r U - c e' + w_0, \\qquad c = (\\alpha - r \\hat\\alpha) G_{ii}, \\qquad
    w_0 = (1 - r) P_{des}'' + c P_{des}' - h F.

(Substitute ``B = diag(r) B_hat``, ``A = -diag(alpha) G`` and
``P_w' = P_des' - e'`` in eqs. (9), (35).) The part of ``d`` that depends on
``U`` and on ``e'`` is now inside the loop, and ``w_0`` depends only on the
reference envelope and the load. If ``||T||_1`` is the L-inf gain from ``w_0``
to ``s`` of that loop, ``|s| <= ||T||_1 max|w_0|`` as long as the law stays
linear, so any ``Phi`` above that keeps it linear for ever. With the nominal
plant ``s' = -(rho/Phi) s + w_0`` and ``||T||_1 = Phi/rho = T_s/kappa``, so

.. math:: \\delta = \\frac{\\kappa}{T_s} \\max_{box} \\|T\\|_1 \\max_{box} |w_0|

is the matched-perturbation bound that gives that ``Phi`` through
``rho = (1 + margin) delta + eta`` and ``Phi = T_s rho / kappa`` (as
:mod:`design.bounds`): it reduces to ``max |w_0|`` for the nominal loop.

How each part is computed:

* ``max |w_0|``: **analytic** outer bound. ``r`` and ``alpha`` are monomials
  in the parameters, so their ranges are those at the box corners; ``c``
  lies in ``[alpha_min - r_max alpha_hat, alpha_max - r_min alpha_hat] G_ii``;
  then ``|1 - r|_max a + |c|_max v + h_max F_bar`` with ``a``, ``v`` the
  reference acceleration and velocity envelopes.
* ``max ||T||_1``: **sampled** on a ``GRID x GRID`` grid of the rectangle of
  ``(r, c)``, each loop sampled at ``T_s`` exactly as the DSP runs it
  (ZOH, one sample of computation delay, rectangle-rule integral), ``w_0``
  held over each sample; ``||T||_1`` is the sum of the absolute impulse
  response. A grid point whose sampled loop is unstable is a
  :class:`~omni_toolbox.exceptions.SpecError`. The 20 % default margin on
  ``rho`` covers the grid, the hold of ``w_0`` and the heading turning
  during the delay (the command uses ``B_w(theta)`` of the sample it was
  computed at, not of the moment it acts);
  ``tests/design/test_guarantee.py`` checks the result in closed-loop
  simulation at the box corners and inside it.

Only symmetric three-wheel layouts qualify (otherwise ``A_w`` couples the
axes and turns with ``theta``); :func:`layer_bound` refuses others.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from design.perturbation import _corner_scalars, _scalars
from omni_toolbox import model
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import SpecError
from omni_toolbox.gains import AxisGains
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = ["GRID", "LayerBound", "layer_bound", "layer_gain"]

GRID = 7
"""Points per side of the ``(r, c)`` grid for ``max ||T||_1``."""

Array = npt.NDArray[np.float64]
_BLOCK = 64


@dataclass(frozen=True, slots=True)
class LayerBound:
    """``delta`` per axis by the boundary-layer analysis (module docstring)."""

    delta: tuple[float, float, float]
    """``kappa / T_s max ||T||_1 max |w_0|``, m/s^2 or rad/s^2."""
    w0_bound: tuple[float, float, float]
    """``max |w_0|``, m/s^2 or rad/s^2."""
    layer_gain: tuple[float, float, float]
    """``max ||T||_1`` over the grid, s."""
    input_gain_ratio: tuple[float, float]
    """``[r_min, r_max]``."""
    damping_range: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    """``[c_min, c_max]`` per axis, 1/s."""


def layer_gain(
    gains: AxisGains, sample_time: float, ratio: Array, damping: Array
) -> tuple[Array, Array]:
    """``||T||_1`` from ``w_0`` to ``s`` and the spectral radius, per ``(r, c)`` pair.

    ``ratio`` and ``damping`` are arrays of one shape ``S``; both results have shape ``S``.
    """
    from scipy.linalg import expm

    kp_eq, ki_eq, kd_eq = gains.equivalent_pid
    r = np.ravel(ratio)
    c = np.ravel(damping)
    count = r.size
    # Van Loan: expm([[A, B], [0, 0]] T_s) gives A_d and B_d of [e, e'] with inputs [U, w_0].
    block = np.zeros((count, 4, 4))
    block[:, 0, 1] = 1.0
    block[:, 1, 1] = -c
    block[:, 1, 2] = r
    block[:, 1, 3] = 1.0
    phi = expm(block * sample_time)
    a_d, b_u, b_w = phi[:, :2, :2], phi[:, :2, 2], phi[:, :2, 3]
    # Closed loop on [z, e, e', U_{k-1}]: z += T_s e; U_k = -(K_p' e + K_d' e' + K_i' z).
    closed = np.zeros((count, 4, 4))
    closed[:, 0, 0] = 1.0
    closed[:, 0, 1] = sample_time
    closed[:, 1:3, 1:3] = a_d
    closed[:, 1:3, 3] = b_u
    closed[:, 3, :3] = -np.array([ki_eq, kp_eq, kd_eq])
    radius = np.max(np.abs(np.linalg.eigvals(closed)), axis=-1)
    output = np.array([gains.kp, gains.kd, 1.0, 0.0])  # s = K_p z + K_d e + e'
    if np.any(radius >= 1.0):
        return np.full(np.shape(ratio), math.inf), radius.reshape(np.shape(ratio))
    # Until the slowest mode has decayed by 1e-9; the tail left is below that fraction.
    steps = math.ceil(math.log(1e-9) / math.log(max(float(np.max(radius)), 1e-3)))
    # Blocks of _BLOCK samples: x_{k+m} = A^m x_k turns the time loop into few matmuls.
    block = np.zeros((count, 4, _BLOCK))
    block[:, 1:3, 0] = b_w
    power = np.broadcast_to(np.eye(4), (count, 4, 4)).copy()
    for k in range(1, _BLOCK):
        block[:, :, k] = np.einsum("bij,bj->bi", closed, block[:, :, k - 1])
    for _ in range(_BLOCK):
        power = closed @ power  # A^m
    response = []
    for _ in range(math.ceil(steps / _BLOCK)):
        response.append(np.einsum("i,bim->bm", output, block))
        block = power @ block
    total = np.sum(np.abs(np.concatenate(response, axis=1)), axis=1)
    return total.reshape(np.shape(ratio)), radius.reshape(np.shape(ratio))


def layer_bound(
    robot: RobotParams,
    uncertainty: UncertaintySpec,
    pd: tuple[tuple[float, float], tuple[float, float], tuple[float, float]],
    *,
    sample_time: float,
    kappa: float,
    velocity_envelope: tuple[float, float, float],
    acceleration_envelope: tuple[float, float, float],
) -> LayerBound:
    """``delta`` per axis for the linear boundary layer (module docstring)."""
    if not model.has_symmetric_layout(robot):
        raise SpecError(
            "bound 'layer' needs three wheels 120 deg apart (A_w diagonal and constant); "
            "use bound 'voltage' for this robot"
        )
    alpha_hat, beta_hat, _ = _scalars(robot)
    scalars = _corner_scalars(robot, uncertainty)
    alpha, beta, h = scalars[:, 0], scalars[:, 1], scalars[:, 2]
    world = model.wheel_matrix(robot)
    gram = np.diag(world @ world.T)  # G_ii, constant for this layout
    ratio = beta / beta_hat
    r_min, r_max = float(np.min(ratio)), float(np.max(ratio))
    c_low = (np.min(alpha, axis=0) - r_max * alpha_hat) * gram
    c_high = (np.max(alpha, axis=0) - r_min * alpha_hat) * gram
    loads = np.array([uncertainty.force, uncertainty.force, uncertainty.torque])
    w0 = (
        max(abs(1.0 - r_min), abs(1.0 - r_max)) * np.asarray(acceleration_envelope)
        + np.maximum(np.abs(c_low), np.abs(c_high)) * np.asarray(velocity_envelope)
        + np.max(h, axis=0) * loads
    )
    gains_l1: list[float] = []
    done: dict[tuple[float, ...], float] = {}
    for index, (kp, kd) in enumerate(pd):
        key = (kp, kd, float(c_low[index]), float(c_high[index]))
        if key not in done:  # x and y usually share everything
            done[key] = _grid_gain(AXES[index], kp, kd, sample_time, kappa, (r_min, r_max), key[2:])
        gains_l1.append(done[key])
    layer = np.array(gains_l1)
    delta = kappa / sample_time * layer * w0
    return LayerBound(
        delta=_triple(delta),
        w0_bound=_triple(w0),
        layer_gain=_triple(layer),
        input_gain_ratio=(r_min, r_max),
        damping_range=tuple(  # type: ignore[arg-type]
            (float(lo), float(hi)) for lo, hi in zip(c_low, c_high, strict=True)
        ),
    )


def _grid_gain(
    axis: str,
    kp: float,
    kd: float,
    sample_time: float,
    kappa: float,
    ratios: tuple[float, float],
    dampings: tuple[float, float],
) -> float:
    """``max ||T||_1`` over the ``(r, c)`` grid of one axis; unstable points are SpecError."""
    layer = AxisGains(kp=kp, kd=kd, rho=kappa, phi=sample_time, kp_pid=1, ki_pid=1, kd_pid=1)
    r_grid, c_grid = np.meshgrid(
        np.linspace(ratios[0], ratios[1], GRID), np.linspace(dampings[0], dampings[1], GRID)
    )
    norms, radius = layer_gain(layer, sample_time, r_grid, c_grid)
    if not np.all(np.isfinite(norms)):
        raise SpecError(
            f"axis {axis}: a plant of the uncertainty box makes the sampled boundary layer "
            f"unstable (|z| = {np.max(radius):.4g}); use a smaller kappa, less uncertainty or "
            "a higher sample rate"
        )
    return float(np.max(norms))


def _triple(values: Array) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))
