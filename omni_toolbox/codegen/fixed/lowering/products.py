"""Products by constants and ``sat(s/Phi)`` with a constant ``Phi``: the lowering's economies.

:class:`ConstantProducts` is a part of the builder of :mod:`.program`. A product is one
32-bit multiply where that is exact (a short constant such as ``K_p``; a value split into
16-bit halves), a 15-bit factor where the error budget allows (the damping feed-forward, the
anti-windup residual, ``1/Phi`` inside the layer), else the exact rounded product of two
32-bit values (``fx_mul``: in int64, or from 16-bit halves on a Cortex-M0 where they are
proven to fit). The precise lowering (``precise``) keeps no 15-bit factor.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from omni_toolbox.codegen.fixed.lowering.nodes import (
    INT32_MAX,
    Node,
    bits,
    frac_for,
    short_constant,
)
from omni_toolbox.codegen.fixed.lowering.ops import rounding_bias

if TYPE_CHECKING:
    from omni_toolbox.codegen.fixed.lowering.graph import Raw

__all__ = ["HALVES_SHIFTS", "ConstantProducts", "halves_fit", "halves_variant"]

HALVES_SHIFTS = (17, 32)
"""The shifts ``s`` that ``fx_mul`` forms from 16-bit halves (:meth:`halves_product`)."""


def halves_variant(a: int, b: int, shift: int) -> int:
    """Which ``fx_mul`` from 16-bit halves is proven for ``|a| <= a``, ``|b| <= b``: 0 none
    (int64), 1 ``fx_mul_<shift>`` (the middle term in two words), 2 ``fx_mul31_<shift>``
    (the middle term ``y`` itself within int32, bounded as in :func:`halves_fit`: fewer
    instructions)."""
    if not halves_fit(a, b, shift):
        return 0
    ah, bh = a // 2**16 + 1, b // 2**16 + 1
    y = (ah + bh) * 0xFFFF + 2**16 + (rounding_bias(shift) >> 16)
    return 2 if y < INT32_MAX else 1


def halves_fit(a: int, b: int, shift: int) -> bool:
    """Whether ``fx_mul_<shift>(a, b)`` from 16-bit halves stays within int32 for all
    ``|a| <= a``, ``|b| <= b`` (integers): ``shift`` in :data:`HALVES_SHIFTS`, and its
    high term ``ah bh 2^(32 - s)`` plus ``y >> (s - 16)`` bounded below ``2^31 - 1``, where
    ``|ah| <= a / 2^16 + 1`` and ``|y|`` is at most the two cross products, the carry of
    the low product and the rounding."""
    if not HALVES_SHIFTS[0] <= shift <= HALVES_SHIFTS[1] or max(a, b) > INT32_MAX:
        return False
    ah, bh = a // 2**16 + 1, b // 2**16 + 1
    y = (ah + bh) * 0xFFFF + 2**16 + (rounding_bias(shift) >> 16)
    return ah * bh * 2 ** (32 - shift) + y // 2 ** (shift - 16) + 2 < INT32_MAX


class ConstantProducts:
    """Lowering of products and of ``sat(s/Phi)`` (module docstring)."""

    nodes: list[Node]
    residual: set[int]
    precise: bool

    def add(self, **kwargs: object) -> int:  # pragma: no cover - provided by the builder
        raise NotImplementedError

    def constant(self, value: float) -> int:  # pragma: no cover - provided by the builder
        raise NotImplementedError

    def product(
        self, operands: list[int], nodes: list[Node], lo: float, hi: float, *, narrow: bool
    ) -> int:
        """A product: on the clamp residual (zero unless a wheel is clamped, the anti-windup
        term) a 15-bit constant, cos/sin in Q15 times the residual split in halves, or 16 x 16
        bits; one 32-bit multiply by a short exact constant; else int64."""
        frac = frac_for(max(abs(lo), abs(hi)))
        # The damping feed-forward (a measured velocity times a constant, eq. (35)) is
        # small against the voltages: its constant rounded to 15 bits costs < 1 mV.
        for a, c in ((0, 1), (1, 0)):
            velocity = nodes[a].op == "input" and (nodes[a].where or ("",))[0] == "velocity"
            if velocity and nodes[c].op == "const" and short_constant(nodes[c].lo) is None:
                index = self.rounded_constant_product(
                    operands[a], nodes[a], nodes[c].lo, frac, lo, hi
                )
                if index is not None:
                    return index
        if narrow and not self.precise:
            for a, c in ((0, 1), (1, 0)):
                if nodes[c].op == "const" and nodes[c].lo != 0.0:
                    index = self.rounded_constant_product(
                        operands[a], nodes[a], nodes[c].lo, frac, lo, hi
                    )
                    if index is not None:
                        return index
            for t, v in ((0, 1), (1, 0)):
                # cos/sin, or a run-time coefficient (beta of the anti-windup), times the
                # residual: the residual whole (split in 16-bit halves), the factor cut to
                # 15 bits (a 15-bit cut of the residual's range would drift the integral
                # under a long saturation).
                residual = operands[v] in self.residual and operands[t] not in self.residual
                trig = nodes[t].op in ("cos", "sin") and nodes[v].op not in ("cos", "sin")
                cut = 15 if trig else max(0, bits(nodes[t]) - 15)
                shift = nodes[v].frac + nodes[t].frac - cut - frac
                coefficient = residual and nodes[t].op == "input" and nodes[t].lo >= 0
                if not (trig or coefficient) or not 8 <= shift <= 46:
                    continue  # within: the high part times 2^(16 - shift) is the result's size
                value = (shift,) if trig else (shift, cut)
                return self.add(
                    op="mulsr",
                    args=(operands[t], operands[v]),
                    frac=frac,
                    lo=lo,
                    hi=hi,
                    value=value,
                )
            ra, rb = (max(0, bits(n) - 15) for n in nodes)
            shift = nodes[0].frac - ra + nodes[1].frac - rb - frac
            return self.add(
                op="mul16", args=tuple(operands), frac=frac, lo=lo, hi=hi, value=(ra, rb, shift)
            )
        for a, c in ((0, 1), (1, 0)):
            if nodes[c].op != "const":
                continue
            # The constant as its integer: -0.4999999999999998 (cos 2 pi/3) is -2^-1 there,
            # and the product by it the same integer as a shift.
            short = short_constant(nodes[c].value[0] * 2.0 ** -nodes[c].frac)
            if short is None:
                continue
            k, j = short
            shift = nodes[a].frac - j - frac
            top = nodes[a].magnitude * 2.0 ** nodes[a].frac + 2.0
            if top * abs(k) < 2**30:
                return self.add(
                    op="mulk", args=(operands[a],), frac=frac, lo=lo, hi=hi, value=(k, 0, shift)
                )
            split = min(shift, 16)
            if 1 <= shift <= 31 and 0 < k < 2**15 and (top / 2**split + 1) * abs(k) < 2**30:
                # Exact in 32 bits: a = ah 2^split + al, a k = (ah k) 2^split + al k.
                return self.add(
                    op="mulks", args=(operands[a],), frac=frac, lo=lo, hi=hi, value=(k, shift, 1)
                )
        return self.halves_product(operands, nodes, frac, lo, hi)

    def halves_product(
        self, operands: list[int], nodes: list[Node], frac: int, lo: float, hi: float
    ) -> int:
        """``round(a b / 2^s)`` exactly: ``fx_mul`` (16-bit halves on a Cortex-M0, whose
        64-bit multiply is a library call) where every term and partial sum of the halves
        is proven to fit int32 (``value = (s, variant)``, :func:`halves_variant`); else the
        int64 expression (``value = ()``).
        """
        shift = nodes[0].frac + nodes[1].frac - frac
        if not any(n.wide for n in nodes):
            # The integers a node takes: its range in its format, plus a slack far above the
            # few LSB by which rounding may carry a value past the analysed range.
            a, b = (math.ceil(n.magnitude * 2.0**n.frac) + 2**16 for n in nodes)
            variant = halves_variant(a, b, shift)
            if variant:
                return self.add(
                    op="mul",
                    args=tuple(operands),
                    frac=frac,
                    lo=lo,
                    hi=hi,
                    value=(shift, variant),
                )
        return self.add(op="mul", args=tuple(operands), frac=frac, lo=lo, hi=hi)

    def rounded_constant_product(
        self, operand: int, node: Node, value: float, frac: int, lo: float, hi: float
    ) -> int | None:
        """``node * value`` with ``value`` rounded to at most 15 bits, exact otherwise (split
        product in 32 bits): relative error 2^-15 of the product itself, not of its range.

        None (the exact product instead) in a precise lowering."""
        if self.precise:
            return None
        top = node.magnitude * 2.0**node.frac + 2.0
        for width in range(15, 9, -1):
            exponent = width - 1 - math.floor(math.log2(abs(value)))
            k = round(abs(value) * 2.0**exponent)
            shift = node.frac + exponent - frac
            split = min(shift, 16)
            if 1 <= shift <= 31 and 0 < k < 2**15 and (top / 2**split + 1) * k < 2**30:
                sign = 1 if value > 0 else -1
                return self.add(
                    op="mulks", args=(operand,), frac=frac, lo=lo, hi=hi, value=(k, shift, sign)
                )
        return None

    def scale(self, operands: list[int], nodes: list[Node], factor: float) -> int:
        """``x * (+-2^k)``: the same integer (negated) in a format ``k`` bits coarser."""
        k = round(math.log2(abs(factor)))
        lo, hi = sorted((nodes[0].lo * factor, nodes[0].hi * factor))
        index = self.add(
            op="scale",
            args=(operands[0],),
            frac=nodes[0].frac - k,
            lo=lo,
            hi=hi,
            value=(1 if factor > 0 else -1,),
        )
        if operands[0] in self.residual:
            self.residual.add(index)
        return index

    def saturation(self, operands: list[int], nodes: list[Node], item: Raw) -> int:
        phi = float(item.const)  # type: ignore[arg-type]
        s = nodes[0]
        limit = max(1, round(phi * 2.0**s.frac))
        if self.precise:
            return self.exact_saturation(operands, s, phi, limit)
        # Inside the layer |s| < Phi: s (1/Phi) in 32 bits, 1/Phi rounded to 15 bits.
        exponent = 14 - math.floor(math.log2(1.0 / phi))
        k = round(2.0**exponent / phi)
        shift = s.frac + exponent - 30
        split = min(shift, 16)
        if 1 <= shift <= 31 and 0 < k < 2**15 and (limit / 2**split + 1) * k < 2**30:
            return self.add(
                op="satdiv",
                args=(operands[0],),
                frac=30,
                lo=-1.0,
                hi=1.0,
                value=(limit, k, shift, 0),
            )
        return self.exact_saturation(operands, s, phi, limit)

    def exact_saturation(self, operands: list[int], s: Node, phi: float, limit: int) -> int:
        """``sat(s/Phi)`` inside the layer as ``s`` times ``1/Phi`` (31 bits) in int64."""
        inverse = self.constant(1.0 / phi)
        c = self.nodes[inverse]
        return self.add(
            op="satdiv",
            args=(operands[0], inverse),
            frac=30,
            lo=-1.0,
            hi=1.0,
            value=(limit, s.frac + c.frac - 30),
        )
