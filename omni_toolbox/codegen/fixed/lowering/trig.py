"""Sine and cosine of a binary angle: a quarter-wave table with cubic interpolation.

A heading is an ``int32`` binary angle: ``2^32`` counts are one turn, so
``theta = counts * 2 pi / 2^32`` and every sum or difference wraps by itself
(two's complement): the heading error ``theta_des - theta`` comes out in
``[-pi, pi)`` with no test, the wrap rule of the laws for every error inside the
operating range. :func:`table` holds ``sin(i h)`` in Q30 at ``h = (pi/2) / 2^bits``
for ``i = 0 .. 2^bits + 3`` (three entries past ``pi/2``; :data:`TABLE` the default of
:data:`SEGMENT_BITS`). Inside segment ``i`` at ``u in [0, 1)`` the value is Newton's
forward interpolation ``f0 + u D1 + u (u - 1) / 2 D2 + u (u - 1) (u - 2) / 6 D3`` (four
entries), with the forward differences ``D1, D2, D3``. Its own error is below
``h^4 / 24``; what is left is the position's cut in the linear term (``2^-19 D1`` at 128
segments, ``2^-18 D1`` at 64) and rounding: 2.4e-8 measured at 128 segments (528 B),
1.2e-7 at 64 (272 B), as much as quadratic interpolation on 128. Linear
interpolation on 128 segments would be ``h^2 / 8`` = 1.9e-5. Every product fits 32 bits
(``D1`` is split in two), so a Cortex-M0 needs no 64-bit helper for it. :func:`sincos`
is the bit-exact model of the C function ``fx_sincos`` the emitter writes.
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
"""Default: ``2^SEGMENT_BITS`` interpolation segments per quarter turn (132 entries, 528 B;
the precise lowering's; the fast one takes half as many)."""
SPLIT = 12
"""``D1`` is split at this bit, so that each half times the 19-bit ``u`` fits 32 bits."""
U_BITS = 19
"""Bits of the position ``u`` in the linear term (``2^-19 D1``: 2.3e-8 at 128 segments)."""
THIRD = 21845
"""``round(2^16 / 3)``, the ``1/3`` of the cubic term."""


@dataclass(frozen=True)
class Interpolation:
    """The shifts of one table size: ``2^bits`` segments.

    Fewer segments have larger differences (``D1 ~ h``, ``D2 ~ h^2``): below 128 segments
    the position in the linear term and the weight ``w`` lose one and two bits per halving
    of the table, which keeps every product within 32 bits."""

    bits: int

    @property
    def fraction_bits(self) -> int:
        """Bits of the position inside a segment (``u 2^fraction_bits``)."""
        return 30 - self.bits

    @property
    def u_shift(self) -> int:
        """The position cut to 16 bits (the quadratic and cubic terms): ``t >> u_shift``."""
        return self.fraction_bits - 16

    @property
    def u_bits(self) -> int:
        """Bits of the position in the linear term (:data:`U_BITS` at 128 segments or more)."""
        return min(U_BITS, 12 + self.bits)

    @property
    def w_frac(self) -> int:
        """Fraction bits of ``w = u (1 - u) / 2`` and of the cubic weight (15 at 128 or more)."""
        return min(15, 2 * self.bits + 1)


def interpolation(bits: int = SEGMENT_BITS) -> Interpolation:
    """The interpolation of a table of ``2^bits`` segments, ``6 <= bits <= 10``."""
    if not 6 <= bits <= 10:
        raise ValueError(f"sin/cos table segment bits must be in [6, 10], got {bits!r}")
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


def _quarter(r: IntArray, bits: int) -> IntArray:
    """``sin(r pi/2 / 2^30)`` in Q30 for ``0 <= r <= 2^30`` (module docstring)."""
    shifts = interpolation(bits)
    values = np.asarray(table(bits), dtype=np.int64)
    i = r >> shifts.fraction_bits
    t = r & ((1 << shifts.fraction_bits) - 1)
    ub, wf = shifts.u_bits, shifts.w_frac
    ul, u16 = t >> (shifts.fraction_bits - ub), t >> shifts.u_shift
    f0, f1, f2, f3 = values[i], values[i + 1], values[i + 2], values[i + 3]
    # As the C forms them, from neighbouring differences (2 f1 alone can exceed int32).
    d1, e1 = f1 - f0, f2 - f1
    d2 = e1 - d1
    d3 = (f3 - f2 - e1) - d2
    # u D1 = (D1 ul) / 2^ub with D1 = dh 2^SPLIT + dl: two products below 2^31.
    high, low = (d1 >> SPLIT) * ul, (d1 & ((1 << SPLIT) - 1)) * ul
    half = 1 << (ub - SPLIT - 1)
    linear = (high + ((low + (1 << (SPLIT - 1))) >> SPLIT) + half) >> (ub - SPLIT)
    # w = u (1 - u) / 2 and c = u (u - 1) (u - 2) / 6 = w (2 - u) / 3, both in Q wf.
    w = (u16 * ((1 << 16) - u16)) >> (33 - wf)
    c = (((w * ((2 << 16) - u16)) >> 16) * THIRD) >> 16
    quadratic = (w * d2 + (1 << (wf - 1))) >> wf
    value = f0 + linear - quadratic + ((c * d3 + (1 << (wf - 1))) >> wf)
    # The C's final min (for a static analysis; never taken at 64 or 128 segments).
    return np.minimum(value, 1 << FRAC)


def sincos(angle: IntArray, bits: int = SEGMENT_BITS) -> tuple[IntArray, IntArray]:
    """``(cos, sin)`` in Q30 of binary angles ``angle`` (int32 values in an int64 array),
    from the table of ``2^bits`` segments."""
    u = np.asarray(angle, dtype=np.int64) & 0xFFFFFFFF
    quadrant = u >> 30
    r = u & 0x3FFFFFFF
    s = _quarter(r, bits)
    c = _quarter((1 << 30) - r, bits)
    sin = np.select([quadrant == 0, quadrant == 1, quadrant == 2], [s, c, -s], -c)
    cos = np.select([quadrant == 0, quadrant == 1, quadrant == 2], [c, -s, -c], s)
    return cos, sin


@functools.cache
def max_error(bits: int = SEGMENT_BITS) -> float:
    """Largest ``|table - exact|`` of the quarter wave, sampled where it peaks.

    The sine of ``r`` on ``[0, 2^30]`` (the quarter every value of sin and cos comes from
    by symmetry) on grids of stride 2^10 and at every count of the first and last 2^10
    of each segment (an exhaustive search over all 2^30 finds 2.42e-8 at 128 segments,
    1 % more). Mostly the cut of ``u`` in the linear term (``2^-19 D1`` at 128 segments,
    ``2^-18 D1`` at 64). Measured once per process and size (about a second).
    """
    shifts = interpolation(bits)
    fraction = shifts.fraction_bits
    edge = np.arange(1 << 10, dtype=np.int64)
    starts = np.arange(1 << bits, dtype=np.int64) << fraction
    ends = starts + (1 << fraction) - 1
    # The cuts of u drop the low bits of the position (4 in the linear term and 7 in the
    # others at 128 segments): the grid at those offsets too, where the cuts are largest.
    grid = np.arange(0, 1 << 30, 1 << 10, dtype=np.int64)
    cuts = ((1 << (fraction - shifts.u_bits)) - 1, (1 << shifts.u_shift) - 1)
    r = np.concatenate(
        [
            *(grid + offset for offset in (0, *cuts, 1023)),
            (starts[:, None] + edge).ravel(),
            (ends[:, None] - edge).ravel(),
        ]
    )
    exact = np.sin(r * (math.pi / 2 / 2**30))
    return float(np.max(np.abs(_quarter(r, bits) / 2.0**FRAC - exact)))
