"""Conventions used everywhere in omni-toolbox: the order of every vector and the signs.

This module is the single source of truth. Every other module, the symbolic
derivation and the generated C headers take their orderings from here.

Frames and pose
---------------
The world frame is fixed; the body frame rotates with the robot by ``theta``
(counter-clockwise positive, radians). The pose is ``P_w = [x, y, theta]``
(eq. (29) writes the reference the same way) and its time derivative
``P_w' = [x', y', theta']`` is the world-frame velocity::

        y_w ^          wheel 2 (d = 120 deg)
            |         \\
            |          \\__ body x_b (wheel 1 drives along it, d = 0)
            |          /
            |         /
            |    wheel 3 (d = 240 deg)
            +------------------> x_w

Wheel ``i`` drives along the body-frame direction ``(cos d_i, sin d_i)`` at a
moment arm ``L``; that is column ``i`` of ``B_k`` (eq. (3)). A positive voltage
on wheel ``i`` pushes the robot along ``+(cos d_i, sin d_i)`` and turns it
counter-clockwise.

Signs
-----
* Tracking error, eq. (30): ``e = P_des - P_w`` (reference minus measurement).
* Eq. (33): ``U = P_des'' - (A_w P_w' + B_w U_C)``, so that ``e'' = U`` (eq. (34)).
* Eq. (35): ``U_C = B_w^{-1} (P_des'' - A_w P_w' - U)``: ``U`` enters with a minus sign.
* Eq. (47)/(52): ``U = -K_p e - K_d e' - rho sat(s / Phi)``.

Mixing conventions (``e = P_w - P_des`` with eq. (35) as written) makes the
switching term destabilising; ``tests/omni_toolbox/test_conventions.py`` checks
these signs on the numeric model.

Heading wrap
------------
``theta`` and ``theta_des`` may each be wrapped or not (any real number, rad):
the laws wrap the heading error ``e_theta = theta_des - theta`` to ``(-pi, pi]``
with :func:`wrap_angle` before it enters anything (the error itself, the ISMC's
stored initial error of eq. (22) and the integral ``int e``), so a heading that
crosses ``+-pi`` never reads as a ``2 pi`` error. The Python controllers, the
simulator and the generated C evaluate the same expression. The position errors
are not wrapped. ``e_theta' = theta_des' - theta'`` needs no wrap.
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np

__all__ = [
    "AXES",
    "POSE",
    "REFERENCE",
    "STATE",
    "VELOCITY",
    "wheel_names",
    "wrap_angle",
]

AXES: Final = ("x", "y", "theta")
"""The three decoupled axes of eq. (34), in the order used by every array."""

POSE: Final = AXES
"""``P_w = [x, y, theta]`` in m, m, rad."""

VELOCITY: Final = ("x_dot", "y_dot", "theta_dot")
"""``P_w' = [x', y', theta']`` in m/s, m/s, rad/s."""

STATE: Final = POSE + VELOCITY
"""The plant state ``[P_w, P_w']`` of eq. (9), in this order."""

REFERENCE: Final = (
    "x_des",
    "y_des",
    "theta_des",
    "x_des_dot",
    "y_des_dot",
    "theta_des_dot",
    "x_des_ddot",
    "y_des_ddot",
    "theta_des_ddot",
)
"""The reference vector ``[P_des, P_des', P_des'']`` (eq. (29) and its derivatives)."""


def wheel_names(n_wheels: int) -> tuple[str, ...]:
    """Names of the wheel voltages ``U_C = [u_1, ..., u_n]`` (eq. (9)), 1-based as in the paper."""
    return tuple(f"u_{i + 1}" for i in range(n_wheels))


_TWO_PI: Final = 2.0 * math.pi


def wrap_angle(angle: Any, *, ceil: Any = np.ceil) -> Any:
    r"""An angle wrapped to ``(-pi, pi]``, rad.

    .. math::

        r = a - 2 \pi \lceil (a - \pi) / (2 \pi) \rceil, \qquad
        \operatorname{wrap}(a) = r - 2 \pi [r > \pi] + 2 \pi [r \le -\pi]

    The first line removes the whole turns; rounding can leave ``r`` one ulp
    outside the interval next to an end (``a = -pi + ulp`` gives ``pi + ulp``),
    which the second line, exact by Sterbenz's lemma, moves back. So the result
    is always in ``(-pi, pi]``: ``pi`` stays ``pi``, ``-pi`` becomes ``pi``, and an
    angle already inside is returned unchanged, bit for bit (``-0.0`` becomes
    ``+0.0``), in double and in single precision. No branch: a ``ceil``, two
    comparisons (0 or 1) and a few multiply-adds.

    Parameters
    ----------
    angle : float, ndarray or CasADi SX
        Any finite angle, rad.
    ceil : callable
        The ``ceil`` of ``angle``'s type: ``numpy.ceil`` (default) or ``casadi.ceil``.
    """
    r = angle - _TWO_PI * ceil((angle - math.pi) / _TWO_PI)
    return r - _TWO_PI * (r > math.pi) + _TWO_PI * (r <= -math.pi)
