"""Wheel layouts in exact arithmetic: the paper's angles, symmetry, orientation, parsing.

The symbolic side of :func:`omni_toolbox.model.has_symmetric_layout`; used by
:mod:`derivation.model` (eq. (2)-(3): the drive directions ``d_k`` of the wheels).
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from derivation._algebra import exact_angle
from omni_toolbox.exceptions import ParameterError, ParameterTypeError

__all__ = [
    "PAPER_WHEEL_ANGLES",
    "angles_from_degrees",
    "exact_angles",
    "has_symmetric_layout_exact",
    "is_paper_layout",
    "layout_orientation",
]

PAPER_WHEEL_ANGLES: tuple[sp.Expr, ...] = (sp.Integer(0), 2 * sp.pi / 3, 4 * sp.pi / 3)
"""The paper's drive directions ``d = (0, 2 pi/3, 4 pi/3)`` (eq. (2)), exact."""


def _same_direction(first: sp.Expr, second: sp.Expr) -> bool:
    """Whether two exact angles differ by a whole number of turns."""
    turns = sp.nsimplify((first - second) / (2 * sp.pi))
    return bool(turns.is_integer)


def is_paper_layout(wheel_angles: Sequence[sp.Expr]) -> bool:
    """Whether ``wheel_angles`` are the paper's ``(0, 2 pi/3, 4 pi/3)`` modulo 2 pi."""
    return len(wheel_angles) == 3 and all(
        _same_direction(a, b) for a, b in zip(wheel_angles, PAPER_WHEEL_ANGLES, strict=True)
    )


def has_symmetric_layout_exact(wheel_angles: Sequence[sp.Expr]) -> bool:
    """The exact twin of :func:`omni_toolbox.model.has_symmetric_layout`, for exact angles.

    True for three wheels 120 deg apart, in either order and with any offset:
    ``{d_1 - d_0, d_2 - d_0} = {2 pi/3, 4 pi/3}`` modulo 2 pi, decided exactly
    (the numeric predicate tests the same condition, that the drive phasors
    ``exp(i d_k)`` sum to zero, to a tolerance). Symbolic angles are never
    symmetric. ``tests/derivation/test_model.py`` checks that both agree.
    """
    if len(wheel_angles) != 3 or any(a.free_symbols for a in wheel_angles):
        return False
    first, second, third = wheel_angles
    third_turns = (2 * sp.pi / 3, 4 * sp.pi / 3)
    return any(
        _same_direction(second - first, a) and _same_direction(third - first, b)
        for a, b in (third_turns, third_turns[::-1])
    )


def layout_orientation(wheel_angles: Sequence[sp.Expr]) -> int:
    """+1 when a symmetric layout's wheels run counter-clockwise (``d_1 = d_0 + 2 pi/3``), else -1.

    The sign of ``det B_k`` and so of ``det B_w`` (eq. (9)).
    """
    return 1 if _same_direction(wheel_angles[1] - wheel_angles[0], 2 * sp.pi / 3) else -1


def exact_angles(wheel_angles: object) -> tuple[sp.Expr, ...]:
    """``wheel_angles`` as exact SymPy angles (rad), at least three; errors name the wheel."""
    if isinstance(wheel_angles, (str, bytes)) or not isinstance(wheel_angles, Sequence):
        raise ParameterTypeError(
            f"wheel_angles must be a sequence of angles in rad, got {wheel_angles!r} "
            f"of type {type(wheel_angles).__name__}"
        )
    angles = tuple(
        exact_angle(value, name=f"wheel_angles[{i}]") for i, value in enumerate(wheel_angles)
    )
    if len(angles) < 3:
        raise ParameterError(
            f"wheel_angles must hold at least 3 wheels, got {len(angles)}: {angles!r}"
        )
    return angles


def angles_from_degrees(text: str) -> tuple[sp.Expr, ...]:
    """Exact angles (rad) from a comma-separated list of degrees, e.g. ``"0,120,240"``.

    Decimal degrees are read exactly (``"22.5"`` is 45/2 deg = pi/8 rad).

    Raises
    ------
    ParameterError
        If an item is not a finite decimal number.
    """
    angles = []
    for index, item in enumerate(text.split(",")):
        token = item.strip()
        try:
            degrees = sp.Rational(token)
        except (TypeError, ValueError, SyntaxError):
            degrees = None
        if degrees is None or not token or not degrees.is_finite:
            raise ParameterError(
                f"wheel angle {index + 1} {token!r} is not a number of degrees; expected a "
                "comma-separated list such as 0,120,240"
            )
        angles.append(degrees * sp.pi / 180)
    return tuple(angles)
