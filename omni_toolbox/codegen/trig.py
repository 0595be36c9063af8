"""``sin`` and ``cos`` of the heading with one argument reduction, as generated C.

The law needs ``cos(theta)`` and ``sin(theta)`` of the same angle. Two library
calls reduce the argument twice (on a Cortex-M4F with newlib, each reduction
costs more than the polynomial); this helper reduces once, by ``pi/2`` with a
three-part Cody-Waite constant, and evaluates both minimax polynomials on
``[-pi/4, pi/4]``. The coefficients and reduction constants are those of the
Cephes library (S. L. Moshier, ``sin.c`` for double, ``sinf.c`` for float).

Accuracy, measured against NumPy's double ``cos``/``sin`` of the same angle
over ``|theta| <= pi`` and up to the fast range
(``tests/omni_toolbox/test_codegen_trig.py``): at most 1.2e-16 in double and
8.4e-8 in float (glibc's ``cosf``/``sinf``: 6.7e-8), absolute. For
``|theta|`` beyond :data:`FAST_RANGE` (where the reduction constants lose
accuracy) the helper returns 0: the C API documents that range as the valid
headings and rejects others (``ERR_INPUT``), so the step never calls the C library.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

from omni_toolbox.codegen.generate import Real

__all__ = ["FAST_RANGE", "sincos_text"]

FAST_RANGE: Final = {"double": 1048576.0, "float": 8192.0}
"""Largest ``|theta|`` (rad) the helper reduces (2^20 and 2^13): the C API's valid headings."""

# Cephes sin.c (double): sin(y) = y + y z P(z), cos(y) = 1 - z/2 + z^2 Q(z), z = y^2.
_DOUBLE = {
    "sin": (
        "1.58962301576546568060e-10",
        "-2.50507477628578072866e-8",
        "2.75573136213857245213e-6",
        "-1.98412698295895385996e-4",
        "8.33333333332211858878e-3",
        "-1.66666666666666307295e-1",
    ),
    "cos": (
        "-1.13585365213876817300e-11",
        "2.08757008419747316778e-9",
        "-2.75573141792967388112e-7",
        "2.48015872888517045348e-5",
        "-1.38888888888730564116e-3",
        "4.16666666666665929218e-2",
    ),
    # pi/2 = PIO2_1 + PIO2_2 + PIO2_3; PIO2_1 has 24 significant bits, so k * PIO2_1 is
    # exact for |k| < 2^29 (twice Cephes' DP1..DP3 for pi/4).
    "pio2": ("1.57079625129699707031", "7.54978941586159635336e-8", "5.39030285815811905290e-15"),
    "two_over_pi": "6.36619772367581382433e-1",
}
# Cephes sinf.c (float).
_FLOAT = {
    "sin": ("-1.9515295891e-4", "8.3321608736e-3", "-1.6666654611e-1"),
    "cos": ("2.443315711809948e-5", "-1.388731625493765e-3", "4.166664568298827e-2"),
    # PIO2_1 = 1.5703125 has 8 significant bits: k * PIO2_1 is exact for |k| < 2^16.
    "pio2": ("1.5703125", "4.837512969970703125e-4", "7.54978995489188216e-8"),
    "two_over_pi": "6.36619772367581382433e-1",
}


def _horner(coefficients: Sequence[str], variable: str, suffix: str) -> str:
    text = coefficients[0] + suffix
    for c in coefficients[1:]:
        text = f"({text} * {variable} + {c}{suffix})"
    return text


def sincos_text(api: str, real: Real) -> str:
    """A ``static`` C function ``int <api>_sincos(theta, trig)``: ``trig = [cos, sin]``.

    It returns 1, or 0 without writing ``trig`` when ``|theta|`` exceeds
    :data:`FAST_RANGE` or ``theta`` is not finite (the step rejects such a heading),
    so it never calls the C library.
    """
    table, f, r = (_FLOAT, "f", "float") if real == "float" else (_DOUBLE, "", "double")
    limit = repr(FAST_RANGE[real]) + f
    sin_poly = _horner(table["sin"], "z", f)
    cos_poly = _horner(table["cos"], "z", f)
    p1, p2, p3 = (c + f for c in table["pio2"])
    fabs = "fabsf" if real == "float" else "fabs"
    magic = ("12582912.0f", "23") if real == "float" else ("6755399441055744.0", "52")
    offset = int(FAST_RANGE[real])  # above |theta| 2/pi in the fast range
    bits = "uint32_t" if real == "float" else "uint64_t"
    return f"""#include <stdint.h>  /* {bits}: the bits of {api}_sincos's shifted angle */

/* [cos(theta), sin(theta)] with one argument reduction (Cephes polynomials, see
   omni_toolbox.codegen.trig); returns 0, trig unset, if |theta| > {FAST_RANGE[real]:g} or NaN. */
static int {api}_sincos({r} theta, {r} trig[2]) {{
  {r} k, y, z, sin_y, cos_y;
  unsigned quadrant;  /* k mod 4 */
  if (!({fabs}(theta) <= {limit})) return 0;
  /* theta = k pi/2 + y with k the nearest integer to theta 2/pi, |y| <= pi/4 (+ rounding). */
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD == 0
  {{
    /* Adding and removing 1.5 2^{magic[1]} rounds to an integer (IEEE round to nearest). The
       sum is 1.5 2^{magic[1]} + k exactly, so its last two mantissa bits are k mod 4: the
       quadrant without a conversion to an integer type (which the proof, Frama-C Eva,
       would need theta bounded for; here any bits are a quadrant). */
    union {{ {r} value; {bits} bits; }} shifted;
    shifted.value = theta * {table["two_over_pi"]}{f} + {magic[0]};
    k = shifted.value - {magic[0]};
    quadrant = (unsigned) (shifted.bits & 3u);
  }}
#else
  {{
    /* With excess precision that trick fails; shifting by {offset} + 1/2 makes the value
       positive, so the conversion's truncation rounds to the nearest integer. */
    long n = (long) (theta * {table["two_over_pi"]}{f} + {offset}.5{f}) - {offset}L;
    k = ({r}) n;
    quadrant = (unsigned) ((unsigned long) n & 3u);
  }}
#endif
  y = ((theta - k * {p1}) - k * {p2}) - k * {p3};
  z = y * y;
  sin_y = y + (y * z) * {sin_poly};
  cos_y = 1.0{f} + z * (-0.5{f} + z * {cos_poly});
  switch (quadrant) {{
    case 0: trig[0] = cos_y; trig[1] = sin_y; break;
    case 1: trig[0] = -sin_y; trig[1] = cos_y; break;
    case 2: trig[0] = -cos_y; trig[1] = -sin_y; break;
    default: trig[0] = sin_y; trig[1] = -cos_y; break;
  }}
  return 1;
}}
"""
