"""A tighter ``delta`` for the ISMC that stays inside its boundary layer (``bound="layer"``).

:mod:`design.perturbation` bounds ``d`` over the whole voltage range, since
``d`` depends on ``U`` (multiplicative uncertainty). Inside the layer,
``|s| < Phi``, the law of eq. (52) is linear: it is the PID
``U = -(K_p' e + K_d' e' + K_i' int e)`` of ``AxisGains.equivalent_pid`` plus
the constant ``(rho/Phi)(K_d e(0) + e'(0))`` the surface of eq. (49) carries
(``s(0) = 0``), with gains that depend only on ``rho / Phi = kappa / T_s``. For a
symmetric three-wheel robot (``A_w``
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
* ``max |s_0|``: sampled on the same grid as ``||T||_1``, from the first
  command ``-K_p e(0) - K_d e'(0)``, until the loop has decayed.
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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from design.perturbation import _corner_scalars, _scalars
from design.transient import expm_small, orbit
from omni_toolbox import model
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import SpecError
from omni_toolbox.gains import AxisGains
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = ["FLOOR_ERROR", "GRID", "LayerBound", "initial_response", "layer_bound", "layer_gain"]

GRID = 7
"""Points per side of the ``(r, c)`` grid for ``max ||T||_1``."""

FLOOR_ERROR = 1e-3
"""Floor of ``delta``: ``|1 - r|_max K_p`` times this error (1 mm, 1 mrad), the perturbation
the worst input gain of the box makes of the PD correction of so small an error."""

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
    transient: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """``max |s_0|``: the largest ``|s|`` the initial errors excite over the grid, m/s or rad/s."""
    floored: tuple[bool, bool, bool] = (False, False, False)
    """Axes whose ``delta`` is the floor of :data:`FLOOR_ERROR`."""


def _closed_loop(
    gains: AxisGains, sample_time: float, ratio: Array, damping: Array
) -> tuple[Array, Array, Array]:
    """The sampled layer loop per ``(r, c)``: its matrix on ``[z, e, e', U_{k-1}]``, ``B_w``
    of ``w_0`` and the spectral radius; ``ratio``, ``damping`` flat of length ``count``."""
    kp_eq, ki_eq, kd_eq = gains.equivalent_pid
    count = ratio.size
    # Van Loan: expm([[A, B], [0, 0]] T_s) gives A_d and B_d of [e, e'] with inputs [U, w_0].
    block = np.zeros((count, 4, 4))
    block[:, 0, 1] = 1.0
    block[:, 1, 1] = -damping
    block[:, 1, 2] = ratio
    block[:, 1, 3] = 1.0
    phi = expm_small(block * sample_time)
    a_d, b_u, b_w = phi[:, :2, :2], phi[:, :2, 2], phi[:, :2, 3]
    # Closed loop on [z, e, e', U_{k-1}]: z += T_s e; U_k = -(K_p' e + K_d' e' + K_i' z).
    closed = np.zeros((count, 4, 4))
    closed[:, 0, 0] = 1.0
    closed[:, 0, 1] = sample_time
    closed[:, 1:3, 1:3] = a_d
    closed[:, 1:3, 3] = b_u
    closed[:, 3, :3] = -np.array([ki_eq, kp_eq, kd_eq])
    radius = np.max(np.abs(np.linalg.eigvals(closed)), axis=-1)
    return closed, b_w, radius


def _decay_steps(radius: Array, fraction: float = 1e-9) -> int:
    """Samples until the slowest mode has decayed by ``fraction`` (the tail is below it)."""
    return math.ceil(math.log(fraction) / math.log(max(float(np.max(radius)), 1e-3)))


def layer_gain(
    gains: AxisGains, sample_time: float, ratio: Array, damping: Array
) -> tuple[Array, Array]:
    """``||T||_1`` from ``w_0`` to ``s`` and the spectral radius, per ``(r, c)`` pair.

    ``ratio`` and ``damping`` are arrays of one shape ``S``; both results have shape ``S``.
    """
    loop = _closed_loop(gains, sample_time, np.ravel(ratio), np.ravel(damping))
    total, radius = _impulse_l1(gains, loop)
    return total.reshape(np.shape(ratio)), radius.reshape(np.shape(ratio))


def _impulse_l1(gains: AxisGains, loop: tuple[Array, Array, Array]) -> tuple[Array, Array]:
    """``sum_k |s_k|`` of the response to a unit ``w_0`` impulse, and the radius (flat)."""
    closed, b_w, radius = loop
    count = closed.shape[0]
    output = np.array([gains.kp, gains.kd, 1.0, 0.0])  # s = K_p z + K_d e + e'
    if np.any(radius >= 1.0):
        return np.full(count, math.inf), radius
    steps = _decay_steps(radius)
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
    return np.sum(np.abs(np.concatenate(response, axis=1)), axis=1), radius


def initial_response(
    gains: AxisGains,
    sample_time: float,
    ratio: Array,
    damping: Array,
    loop: tuple[Array, Array, Array] | None = None,
) -> tuple[Array, Array]:
    """``s_k`` of the layer loop from a unit initial error and from a unit initial rate.

    The surface of eq. (49) subtracts ``K_d e(0) + e'(0)``, so the law inside the
    layer is the equivalent PID plus the constant ``(rho/Phi)(K_d e(0) + e'(0))``;
    the first command (sample 0) is ``-K_p e(0) - K_d e'(0)`` (``s(0) = 0``). Off
    the nominal plant that start excites ``s``. Returns two arrays of shape
    ``(count, steps)`` for ``(e(0), e'(0)) = (1, 0)`` and ``(0, 1)``; ``s`` is
    linear in the initial error. ``ratio``, ``damping`` are flat of length ``count``.
    """
    closed, _, radius = loop or _closed_loop(gains, sample_time, ratio, damping)
    count = closed.shape[0]
    if np.any(radius >= 1.0):
        raise SpecError(
            f"the sampled boundary layer is unstable (|z| = {np.max(radius):.4g}); use a "
            "smaller kappa, less uncertainty or a higher sample rate"
        )
    # Only the peak of |s| counts, and it comes early (the start excites the loop, which
    # then decays); 1e-4 of the slowest mode is far below what the 20 % margin absorbs.
    steps = _decay_steps(radius, 1e-4)
    gain = gains.rho / gains.phi
    responses = []
    for error, rate in ((1.0, 0.0), (0.0, 1.0)):
        offset = gains.kd * error + rate
        augmented = np.zeros((count, 5, 5))
        augmented[:, :4, :4] = closed
        augmented[:, 3, 4] = gain * offset
        augmented[:, 4, 4] = 1.0
        start = np.tile([0.0, error, rate, -gains.kp * error - gains.kd * rate, 1.0], (count, 1))
        states = orbit(augmented, start, steps)  # (count, steps, 5)
        output = np.array([gains.kp, gains.kd, 1.0, 0.0, -offset])
        responses.append(states @ output)
    return responses[0], responses[1]


def layer_bound(
    robot: RobotParams,
    uncertainty: UncertaintySpec,
    pd: tuple[tuple[float, float], tuple[float, float], tuple[float, float]],
    *,
    sample_time: float,
    kappa: float,
    velocity_envelope: tuple[float, float, float],
    acceleration_envelope: tuple[float, float, float],
    initial: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]] = (),
) -> LayerBound:
    """``delta`` per axis for the linear boundary layer (module docstring).

    ``initial`` holds the initial error ``(e(0), e'(0))`` of each design scenario
    (m, m, rad and per s).
    """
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
    starts = [(np.asarray(e, dtype=float), np.asarray(de, dtype=float)) for e, de in initial]
    grid: dict[tuple[float, ...], tuple[float, Array, Array]] = {}
    layer, transient = np.zeros(3), np.zeros(3)
    for index, (kp, kd) in enumerate(pd):
        # x and y share their grid; rounding keeps round-off from splitting them.
        key = (kp, kd, float(f"{c_low[index]:.12g}"), float(f"{c_high[index]:.12g}"))
        if key not in grid:
            grid[key] = _grid_gain(
                AXES[index], kp, kd, sample_time, kappa, (r_min, r_max), key[2:], bool(starts)
            )
        layer[index], unit_error, unit_rate = grid[key]
        for error, rate in starts:
            response = error[index] * unit_error + rate[index] * unit_rate
            transient[index] = max(transient[index], float(np.max(np.abs(response), initial=0.0)))
    delta = kappa / sample_time * (layer * w0 + transient)
    # An axis the scenarios do not excite would get rho = 0 off the nominal plant; keep the
    # perturbation of the worst input gain at a small acceleration request (module docstring).
    kp_axes = np.array([kp for kp, _ in pd])
    floor = max(abs(1.0 - r_min), abs(1.0 - r_max)) * kp_axes * FLOOR_ERROR
    floored = tuple(bool(f) for f in (delta < floor))
    delta = np.maximum(delta, floor)
    return LayerBound(
        delta=_triple(delta),
        w0_bound=_triple(w0),
        layer_gain=_triple(layer),
        input_gain_ratio=(r_min, r_max),
        damping_range=tuple(  # type: ignore[arg-type]
            (float(lo), float(hi)) for lo, hi in zip(c_low, c_high, strict=True)
        ),
        transient=_triple(transient),
        floored=floored,  # type: ignore[arg-type]
    )


def _grid_gain(
    axis: str,
    kp: float,
    kd: float,
    sample_time: float,
    kappa: float,
    ratios: tuple[float, float],
    dampings: tuple[float, float],
    with_start: bool,
) -> tuple[float, Array, Array]:
    """``max ||T||_1`` over the ``(r, c)`` grid of one axis, and the unit initial responses.

    The responses (:func:`initial_response`) have shape ``(GRID^2, steps)``; empty
    when ``with_start`` is false. Unstable grid points are a SpecError.
    """
    layer = AxisGains(kp=kp, kd=kd, rho=kappa, phi=sample_time, kp_pid=1, ki_pid=1, kd_pid=1)
    r_grid, c_grid = np.meshgrid(
        np.linspace(ratios[0], ratios[1], GRID), np.linspace(dampings[0], dampings[1], GRID)
    )
    loop = _closed_loop(layer, sample_time, np.ravel(r_grid), np.ravel(c_grid))
    norms, radius = _impulse_l1(layer, loop)
    if not np.all(np.isfinite(norms)):
        raise SpecError(
            f"axis {axis}: a plant of the uncertainty box makes the sampled boundary layer "
            f"unstable (|z| = {np.max(radius):.4g}); use a smaller kappa, less uncertainty or "
            "a higher sample rate"
        )
    if not with_start:
        empty = np.zeros((r_grid.size, 0))
        return float(np.max(norms)), empty, empty
    unit_error, unit_rate = initial_response(layer, sample_time, np.ravel(r_grid), np.ravel(c_grid))
    return float(np.max(norms)), unit_error, unit_rate


def _triple(values: Array) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))
