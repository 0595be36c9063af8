"""Exact angles and the trigonometric zero test of derivation._algebra."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp

from derivation._algebra import exact_angle, matrix_vanishes, trig_reduce, vanishes
from omni_toolbox.exceptions import ParameterError, ParameterTypeError

theta, phi = sp.symbols("theta phi", real=True)


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (0.0, sp.Integer(0)),
        (2 * math.pi / 3, 2 * sp.pi / 3),
        (4 * math.pi / 3, 4 * sp.pi / 3),
        (math.pi / 4, sp.pi / 4),
        (-7 * math.pi / 4, -7 * sp.pi / 4),
        (math.radians(22.5), sp.pi / 8),
        (np.float64(math.pi / 2), sp.pi / 2),
        (3, sp.Integer(3)),
        (Fraction(1, 3), sp.Rational(1, 3)),
        (sp.pi / 5, sp.pi / 5),
    ],
)
def test_exact_angle_recognises_multiples_of_pi(value: object, expected: sp.Expr) -> None:
    assert exact_angle(value) == expected


def test_exact_angle_keeps_other_floats_exactly() -> None:
    angle = exact_angle(0.3)
    assert not angle.has(sp.pi)
    assert angle == sp.Rational(0.3)  # the binary value of the float, not 3/10
    assert float(angle) == 0.3


def test_exact_angle_rejects_bad_values() -> None:
    with pytest.raises(ParameterTypeError, match="wheel_angles\\[1\\] must be a real number"):
        exact_angle("1", name="wheel_angles[1]")
    with pytest.raises(ParameterError, match="finite"):
        exact_angle(math.inf)
    with pytest.raises(ParameterTypeError):
        exact_angle(True)


@pytest.mark.parametrize(
    "expr",
    [
        sp.sin(theta) ** 2 + sp.cos(theta) ** 2 - 1,
        sp.cos(theta + 2 * sp.pi / 3) + sp.cos(theta + 4 * sp.pi / 3) + sp.cos(theta),
        sp.sin(2 * theta) - 2 * sp.sin(theta) * sp.cos(theta),
        sp.cos(theta + phi) - sp.cos(theta) * sp.cos(phi) + sp.sin(theta) * sp.sin(phi),
        (sp.sin(theta) ** 4 - sp.cos(theta) ** 4) - (sp.sin(theta) ** 2 - sp.cos(theta) ** 2),
        1 / (1 + sp.cos(theta) ** 2) - 1 / (2 - sp.sin(theta) ** 2),
    ],
)
def test_vanishes_on_identities(expr: sp.Expr) -> None:
    assert vanishes(expr)


@pytest.mark.parametrize(
    "expr",
    [
        sp.sin(theta) - sp.cos(theta),
        sp.sin(theta) ** 2 + sp.cos(theta) ** 2,
        sp.cos(theta + sp.pi / 3) - sp.cos(theta),
        sp.sqrt(3) / 2 - sp.sin(sp.pi / 4),
        sp.Symbol("x") - sp.Symbol("y"),
    ],
)
def test_vanishes_rejects_non_zero(expr: sp.Expr) -> None:
    assert not vanishes(expr)


def test_trig_reduce_simplifies_without_changing_value() -> None:
    expr = 3 * sp.cos(theta) ** 2 + 3 * sp.sin(theta) ** 2 + sp.cos(theta + sp.pi / 2)
    reduced = trig_reduce(expr)
    assert reduced == 3 - sp.sin(theta)


def test_matrix_vanishes_reports_the_entries() -> None:
    matrix = sp.Matrix([[0, sp.sin(theta) ** 2 + sp.cos(theta) ** 2 - 1], [theta, 0]])
    assert matrix_vanishes(matrix) == [(2, theta)]
