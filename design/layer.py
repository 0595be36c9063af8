"""``delta`` of the boundary-layer bound (``bound="layer"``): the smallest ``rho`` the proof allows.

Inside the layer the law of eq. (52) is linear with ``rho / Phi = kappa / T_s``, and
:mod:`design.sampled` proves a bound ``S`` of ``|s_k|`` for every plant of the box that
does not depend on ``Phi``. Any ``Phi >= S`` keeps the law linear for ever, so

.. math:: \\delta = \\frac{\\kappa}{T_s} S

gives, through ``rho = (1 + margin) delta + eta`` and ``Phi = T_s rho / kappa``
(:mod:`design.bounds`), ``Phi = (1 + margin) S + T_s eta / kappa >= S``: the margin is
a margin, not a cover for anything left out.

An axis that nothing excites has ``S = 0`` and would get ``rho = 0``, where the law is
the PD alone and no longer the one analysed; the floor of :data:`FLOOR_ERROR` keeps
``rho > 0`` there (any ``Phi > 0`` holds ``s = 0``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from design.sampled import SampledBound

__all__ = ["FLOOR_ERROR", "LayerBound", "layer_bound"]

FLOOR_ERROR = 1e-3
"""Floor of ``delta``: ``|1 - r|_max K_p`` times this error (1 mm, 1 mrad), or ``K_p`` times it
for an exact box, so that ``rho > 0`` on every axis."""


@dataclass(frozen=True, slots=True)
class LayerBound:
    """``delta`` per axis by the boundary-layer analysis (module docstring)."""

    delta: tuple[float, float, float]
    """``kappa / T_s S``, or the floor; m/s^2 or rad/s^2."""
    surface: tuple[float, float, float]
    """``S``: the proven bound of ``|s_k|`` (:mod:`design.sampled`), m/s or rad/s."""
    floored: tuple[bool, bool, bool] = (False, False, False)
    """Axes whose ``delta`` is the floor of :data:`FLOOR_ERROR`."""


def layer_bound(
    sampled: SampledBound,
    pd: Sequence[tuple[float, float]],
    *,
    sample_time: float,
    kappa: float,
    input_gain_ratio: tuple[float, float],
) -> LayerBound:
    """``delta`` per axis from the sampled certificate's ``|s_k|`` bound (module docstring)."""
    delta = kappa / sample_time * np.asarray(sampled.surface)
    spread = max(abs(1.0 - input_gain_ratio[0]), abs(1.0 - input_gain_ratio[1]))
    floor = (spread if spread > 0.0 else 1.0) * np.array([kp for kp, _ in pd]) * FLOOR_ERROR
    floored = tuple(bool(f) for f in (delta < floor))
    delta = np.maximum(delta, floor)
    return LayerBound(
        delta=(float(delta[0]), float(delta[1]), float(delta[2])),
        surface=sampled.surface,
        floored=floored,  # type: ignore[arg-type]
    )
