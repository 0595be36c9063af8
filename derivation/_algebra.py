"""Exact algebra helpers: exact wheel angles and a decision procedure for trigonometric zeros.

``sympy.simplify`` is slow and not a proof: when it returns something non-zero
the expression may still vanish. Every identity in this package is instead
decided by :func:`vanishes`, which is exact and fast for the expressions that
occur here (rational functions of the parameters, polynomial in the sines and
cosines of a few angles):

1. expand sums inside ``sin``/``cos`` (``expand_trig``), so every trigonometric
   atom has an atomic argument (``theta``, a wheel-angle symbol or a number);
2. bring the expression over one denominator and keep the numerator;
3. replace ``sin(a)``, ``cos(a)`` by new symbols ``S_a``, ``C_a`` and reduce the
   polynomial modulo ``S_a^2 + C_a^2 - 1`` for every angle ``a``.

The reduced polynomial has degree <= 1 in each ``S_a``; such a representative is
unique, so the expression is identically zero if and only if it reduces to 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from fractions import Fraction

import sympy as sp

from omni_toolbox.exceptions import ParameterError, ParameterTypeError

__all__ = ["exact_angle", "matrix_vanishes", "trig_reduce", "vanishes"]

# Largest denominator q accepted when recognising a float angle as (p/q) pi.
# 720 covers every whole or half degree and every regular layout up to 24 wheels.
_MAX_DENOMINATOR = 720
# A float angle is read as (p/q) pi only when it is that value to within rounding.
_ANGLE_TOLERANCE = 4e-15


def exact_angle(value: object, *, name: str = "wheel angle") -> sp.Expr:
    """An exact SymPy angle (rad) for ``value``.

    SymPy expressions and symbols are kept as given. A float that is the double
    nearest to a rational multiple ``(p/q) pi`` with ``q <= 720`` (e.g.
    ``2 * math.pi / 3``) becomes that exact multiple; any other real number is
    converted to the exact rational number it holds, so nothing is rounded.
    """
    if isinstance(value, sp.Basic):
        expr = sp.sympify(value)
        if not isinstance(expr, sp.Expr) or expr.is_real is False:
            raise ParameterError(f"{name} must be a real SymPy expression in rad, got {value!r}")
        return expr
    if isinstance(value, bool) or not isinstance(value, (int, float, Fraction)):
        try:
            import numpy as np

            if isinstance(value, (np.integer, np.floating)):
                return exact_angle(value.item(), name=name)
        except ImportError:  # pragma: no cover - numpy is a dependency
            pass
        raise ParameterTypeError(
            f"{name} must be a real number or SymPy expression in rad, got {value!r} "
            f"of type {type(value).__name__}"
        )
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(f"{name} must be a finite angle in rad, got {value!r}")
    if isinstance(value, (int, Fraction)):
        return sp.Rational(value)
    ratio = Fraction(value / math.pi).limit_denominator(_MAX_DENOMINATOR)
    if abs(float(ratio) * math.pi - value) <= _ANGLE_TOLERANCE * max(1.0, abs(value)):
        return sp.Rational(ratio.numerator, ratio.denominator) * sp.pi
    return sp.Rational(value)


def _trig_atoms(expr: sp.Basic) -> set[sp.Expr]:
    return {atom.args[0] for atom in expr.atoms(sp.sin, sp.cos)}


def _reduce_numerator(expr: sp.Expr) -> tuple[sp.Expr, sp.Expr, dict[sp.Symbol, sp.Expr]]:
    """Numerator reduced modulo sin^2 + cos^2 = 1, the denominator, and the back-substitution."""
    expr = sp.expand_trig(sp.sympify(expr))
    numerator, denominator = sp.fraction(sp.together(expr))
    back: dict[sp.Symbol, sp.Expr] = {}
    forward: dict[sp.Expr, sp.Symbol] = {}
    pairs = []
    for index, argument in enumerate(sorted(_trig_atoms(numerator), key=sp.default_sort_key)):
        sine, cosine = sp.Dummy(f"S{index}"), sp.Dummy(f"C{index}")
        forward[sp.sin(argument)] = sine
        forward[sp.cos(argument)] = cosine
        back[sine], back[cosine] = sp.sin(argument), sp.cos(argument)
        pairs.append((sine, cosine))
    polynomial = sp.expand(numerator.xreplace(forward))
    if pairs:
        # One pass for all angles: S^k -> S^(k mod 2) (1 - C^2)^(k // 2), then expand.
        cosine_of = dict(pairs)

        def is_high_sine_power(node: sp.Basic) -> bool:
            return bool(
                node.is_Pow and node.base in cosine_of and node.exp.is_Integer and node.exp >= 2
            )

        def lower(node: sp.Pow) -> sp.Expr:
            base, exp = node.base, int(node.exp)
            return base ** (exp % 2) * (1 - cosine_of[base] ** 2) ** (exp // 2)

        polynomial = sp.expand(polynomial.replace(is_high_sine_power, lower))
    return polynomial, denominator, back


def vanishes(expr: sp.Expr) -> bool:
    """Whether ``expr`` is identically zero (exact; see the module docstring)."""
    polynomial, _, _ = _reduce_numerator(expr)
    return bool(polynomial == 0)


def trig_reduce(expr: sp.Expr) -> sp.Expr:
    """A simplified equivalent of ``expr``: ``sin^2 -> 1 - cos^2`` reduced, then factored.

    Used to present derived matrices (e.g. ``cos^2 + sin^2`` becomes 1); it is
    cheap because it never calls ``simplify``.
    """
    polynomial, denominator, back = _reduce_numerator(expr)
    return sp.factor_terms(sp.cancel(polynomial.xreplace(back) / denominator))


def matrix_vanishes(matrix: sp.MatrixBase | Iterable[sp.Expr]) -> list[tuple[int, sp.Expr]]:
    """Indices (flat, row-major) and values of the entries of ``matrix`` that do not vanish."""
    entries = list(matrix)
    return [(index, entry) for index, entry in enumerate(entries) if not vanishes(entry)]
