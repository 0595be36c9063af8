"""Sine and cosine of a binary angle: a quarter-wave table with quadratic interpolation.

A heading is an ``int32`` binary angle: ``2^32`` counts are one turn, so
``theta = counts * 2 pi / 2^32`` and every sum or difference wraps by itself
(two's complement): the heading error ``theta_des - theta`` comes out in
``[-pi, pi)`` with no test, the wrap rule of the laws for every error inside the
operating range. :func:`table` holds ``sin(i h)`` in Q30 at ``h = (pi/2) / 2^bits``
for ``i = 0 .. 2^bits + 3`` (three entries past ``pi/2``; :data:`TABLE` the default of
:data:`SEGMENT_BITS`). Inside segment ``i`` at ``u in [0, 1)`` the value is Newton's
forward interpolation, ``f0 + u D1 + u (u - 1) / 2 D2`` (quadratic, three entries) and
optionally ``+ u (u - 1) (u - 2) / 6 D3`` (cubic, four), with the forward differences
``D1, D2, D3``. Quadratic: error about ``0.064 h^3`` (1.2e-7 at 128
segments); cubic: its own error is below ``h^4 / 24`` (1e-9), what is left is the
position's cut to 19 bits in the linear term, ``2^-19 D1``, and rounding (2.4e-8
measured), for about 50 more Cortex-M0 instructions per step. Linear interpolation on
the same table would be ``h^2 / 8`` = 1.9e-5. Every product fits 32 bits (``D1`` is
split in two), so a Cortex-M0 needs no 64-bit helper for it. :func:`sincos` is the
bit-exact model of the C function ``fx_sincos`` the emitter writes for that choice.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "FRAC",
    "SEGMENT_BITS",
    "SPLIT",
    "TABLE",
    "Interpolation",
    "interpolation",
    "max_error",
    "sincos",
    "table",
    "table_bytes",
]

IntArray = npt.NDArray[np.int64]

FRAC = 30
"""Fraction bits of the table and of the returned sine and cosine (Q30)."""
SEGMENT_BITS = 7
"""Default: ``2^SEGMENT_BITS`` interpolation segments per quarter turn (130 entries, 520 B)."""
SPLIT = 12
"""``D1`` is split at this bit, so that each half times the 19-bit ``u`` fits 32 bits."""
U_BITS = 19
"""Bits of the position ``u`` in the linear term (``2^-19 D1``: 2.3e-8 at 128 segments)."""
THIRD = 21845
"""``round(2^16 / 3)``, the ``1/3`` of the cubic term."""


@dataclass(frozen=True)
class Interpolation:
    """The shifts of one table size: ``2^bits`` segments."""

    bits: int

    @property
    def fraction_bits(self) -> int:
        """Bits of the position inside a segment (``u 2^fraction_bits``)."""
        return 30 - self.bits

    @property
    def u_shift(self) -> int:
        """The position cut to 16 bits (the quadratic and cubic terms): ``t >> u_shift``."""
        return self.fraction_bits - 16


def interpolation(bits: int = SEGMENT_BITS) -> Interpolation:
    """The interpolation of a table of ``2^bits`` segments (``7 <= bits <= 10``: fewer
    segments would overflow the 32-bit product of ``D2``)."""
    if not 7 <= bits <= 10:
        raise ValueError(f"sin/cos table segment bits must be in [7, 10], got {bits!r}")
    return Interpolation(bits)


@functools.cache
def table(bits: int = SEGMENT_BITS) -> tuple[int, ...]:
    """``round(sin(i pi/2 / 2^bits) 2^30)`` for ``i = 0 .. 2^bits + 3``."""
    return tuple(round(math.sin(i * math.pi / 2 / 2**bits) * 2**FRAC) for i in range(2**bits + 4))


TABLE: tuple[int, ...] = table(SEGMENT_BITS)
"""The default table (:func:`table` of :data:`SEGMENT_BITS`)."""


def table_bytes(bits: int = SEGMENT_BITS) -> int:
    """Flash bytes of the table (``int32`` entries)."""
    return 4 * len(table(bits))


def _quarter(r: IntArray, bits: int, cubic: bool) -> IntArray:
    """``sin(r pi/2 / 2^30)`` in Q30 for ``0 <= r <= 2^30`` (module docstring)."""
    shifts = interpolation(bits)
    values = np.asarray(table(bits), dtype=np.int64)
    i = r >> shifts.fraction_bits
    t = r & ((1 << shifts.fraction_bits) - 1)
    u19, u16 = t >> (shifts.fraction_bits - U_BITS), t >> shifts.u_shift
    f0, f1, f2, f3 = values[i], values[i + 1], values[i + 2], values[i + 3]
    # As the C forms them, from neighbouring differences (2 f1 alone can exceed int32).
    d1, e1 = f1 - f0, f2 - f1
    d2 = e1 - d1
    d3 = (f3 - f2 - e1) - d2
    # u D1 = (D1 u19) / 2^19 with D1 = dh 2^SPLIT + dl: two products below 2^31.
    high, low = (d1 >> SPLIT) * u19, (d1 & ((1 << SPLIT) - 1)) * u19
    half = 1 << (U_BITS - SPLIT - 1)
    linear = (high + ((low + (1 << (SPLIT - 1))) >> SPLIT) + half) >> (U_BITS - SPLIT)
    # w = u (1 - u) / 2 and c = u (u - 1) (u - 2) / 6 = w (2 - u) / 3, both Q15.
    w = (u16 * ((1 << 16) - u16)) >> 18
    value = f0 + linear - ((w * d2 + (1 << 14)) >> 15)
    if not cubic:
        return value
    c = (((w * ((2 << 16) - u16)) >> 16) * THIRD) >> 16
    return value + ((c * d3 + (1 << 14)) >> 15)


def sincos(
    angle: IntArray, bits: int = SEGMENT_BITS, cubic: bool = False
) -> tuple[IntArray, IntArray]:
    """``(cos, sin)`` in Q30 of binary angles ``angle`` (int32 values in an int64 array).

    ``cubic``: with the cubic term (module docstring), else quadratic interpolation.
    """
    u = np.asarray(angle, dtype=np.int64) & 0xFFFFFFFF
    quadrant = u >> 30
    r = u & 0x3FFFFFFF
    s = _quarter(r, bits, cubic)
    c = _quarter((1 << 30) - r, bits, cubic)
    sin = np.select([quadrant == 0, quadrant == 1, quadrant == 2], [s, c, -s], -c)
    cos = np.select([quadrant == 0, quadrant == 1, quadrant == 2], [c, -s, -c], s)
    return cos, sin


@functools.cache
def max_error(bits: int = SEGMENT_BITS, cubic: bool = False) -> float:
    """Largest ``|table - exact|`` of the quarter wave, sampled where it peaks.

    The sine of ``r`` on ``[0, 2^30]`` (the quarter every value of sin and cos comes from
    by symmetry) on grids of stride 2^10 and at every count of the first and last 2^10
    of each segment (an exhaustive search over all 2^30 finds 1.196e-7 and 2.42e-8 at
    128 segments, 1 % more). Quadratic: about ``0.064 h^3`` with ``h = pi/2 / 2^bits``;
    cubic: the cut of ``u`` to 19 bits (``2^-19 D1``). Measured once per process and
    size (about a second).
    """
    fraction = interpolation(bits).fraction_bits
    edge = np.arange(1 << 10, dtype=np.int64)
    starts = np.arange(1 << bits, dtype=np.int64) << fraction
    ends = starts + (1 << fraction) - 1
    # The cuts of u drop the low 4 (linear term) and 7 (the others) bits of the position:
    # the grid at those offsets too, where the cuts are largest.
    grid = np.arange(0, 1 << 30, 1 << 10, dtype=np.int64)
    r = np.concatenate(
        [
            *(grid + offset for offset in (0, 15, 127, 1023)),
            (starts[:, None] + edge).ravel(),
            (ends[:, None] - edge).ravel(),
        ]
    )
    exact = np.sin(r * (math.pi / 2 / 2**30))
    return float(np.max(np.abs(_quarter(r, bits, cubic) / 2.0**FRAC - exact)))
