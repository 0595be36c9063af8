"""Sine and cosine of a binary angle: a quarter-wave table with linear interpolation.

A heading is an ``int32`` binary angle: ``2^32`` counts are one turn, so
``theta = counts * 2 pi / 2^32`` and every sum or difference wraps by itself
(two's complement): the heading error ``theta_des - theta`` comes out in
``[-pi, pi)`` with no test, the wrap rule of the laws for every error inside the
operating range. :data:`TABLE` holds ``sin`` on ``[0, pi/2]`` at ``2^SEGMENT_BITS``
segments in Q30 (one padding entry); :func:`sincos` is the bit-exact model of the
C function ``fx_sincos`` the emitter writes.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import numpy.typing as npt

__all__ = ["FRAC", "SEGMENT_BITS", "TABLE", "max_error", "sincos", "table_bytes"]

IntArray = npt.NDArray[np.int64]

FRAC = 30
"""Fraction bits of the table and of the returned sine and cosine (Q30)."""
SEGMENT_BITS = 7
"""``2^SEGMENT_BITS`` interpolation segments per quarter turn."""
_FRACTION_BITS = 30 - SEGMENT_BITS  # bits of the position inside a segment
_D_SHIFT = 9  # table differences are below 2^24: 15 bits after this shift
_T_SHIFT = _FRACTION_BITS - 15  # the position inside a segment, 15 bits
_P_SHIFT = _FRACTION_BITS - _D_SHIFT - _T_SHIFT

TABLE: tuple[int, ...] = (
    *(
        round(math.sin(i * math.pi / 2 / 2**SEGMENT_BITS) * 2**FRAC)
        for i in range(2**SEGMENT_BITS + 1)
    ),
    2**FRAC,
)
"""``round(sin(i pi/2 / 2^SEGMENT_BITS) 2^30)``, ``i = 0..2^SEGMENT_BITS``, plus a pad entry."""


def table_bytes() -> int:
    """Flash bytes of the table (``int32`` entries)."""
    return 4 * len(TABLE)


def _quarter(r: IntArray) -> IntArray:
    """``sin(r pi/2 / 2^30)`` in Q30 for ``0 <= r <= 2^30`` (table + interpolation)."""
    table = np.asarray(TABLE, dtype=np.int64)
    i = r >> _FRACTION_BITS
    t = r & ((1 << _FRACTION_BITS) - 1)
    a = table[i]
    b = table[i + 1]
    # Both factors cut to 15 bits, so the product is one 32-bit multiply.
    d, u = (b - a) >> _D_SHIFT, t >> _T_SHIFT
    return a + ((d * u + (1 << (_P_SHIFT - 1))) >> _P_SHIFT)


def sincos(angle: IntArray) -> tuple[IntArray, IntArray]:
    """``(cos, sin)`` in Q30 of binary angles ``angle`` (int32 values in an int64 array)."""
    u = np.asarray(angle, dtype=np.int64) & 0xFFFFFFFF
    quadrant = u >> 30
    r = u & 0x3FFFFFFF
    s = _quarter(r)
    c = _quarter((1 << 30) - r)
    sin = np.select([quadrant == 0, quadrant == 1, quadrant == 2], [s, c, -s], -c)
    cos = np.select([quadrant == 0, quadrant == 1, quadrant == 2], [c, -s, -c], s)
    return cos, sin


@functools.cache
def max_error() -> float:
    """Largest ``|table - exact|`` of sin and cos over a dense grid of every segment.

    About ``h^2/8`` with ``h = pi/2 / 2^SEGMENT_BITS``, plus the 15-bit cut of the
    interpolation's factors; measured once per process (about a second).
    """
    counts = np.arange(0, 2**32, 2**32 // 2**22, dtype=np.int64) + 12345
    cos, sin = sincos(counts)
    theta = counts * (2.0 * math.pi / 2**32)
    return float(
        max(
            np.max(np.abs(sin / 2.0**FRAC - np.sin(theta))),
            np.max(np.abs(cos / 2.0**FRAC - np.cos(theta))),
        )
    )
