"""Lowering of the integral updates ``x + T_s * integrand`` into int64 accumulators.

:class:`Accumulators` is a part of the builder of :mod:`.program`: the integrand is
summed exactly in int64 (``wadd``/``wsub``), times ``T_s`` into the accumulator's format
(``wmulc``, fine enough that one LSB of the error times ``T_s`` is at least two LSB of
the accumulator: no increment is lost), and added with saturation at the declared
integral bound (``accadd``).
"""

from __future__ import annotations

import math

from omni_toolbox.codegen.fixed.lowering.nodes import Node, interval, sum_plan
from omni_toolbox.exceptions import FixedPointError

__all__ = ["Accumulators"]


class Accumulators:
    """Lowering of the integral updates (module docstring)."""

    nodes: list[Node]
    strict: bool

    def add(self, **kwargs: object) -> int:  # pragma: no cover - provided by the builder
        raise NotImplementedError

    def wide_sum(self, op: str, operands: list[int], nodes: list[Node]) -> int:
        cap = min(n.frac for n in nodes) + 30
        _, _, frac = sum_plan(cap, nodes[0].frac, nodes[1].frac)
        lo, hi = interval(op, nodes)
        return self.add(
            op="w" + op, args=tuple(operands), frac=frac, lo=lo, hi=hi, wide=True, value=(cap,)
        )

    def increment(self, operands: list[int], nodes: list[Node]) -> int:
        """``T_s * integrand`` into the accumulator format (int64 times a constant)."""
        w, c = (0, 1) if nodes[1].op == "const" else (1, 0)
        if nodes[c].op != "const":
            raise FixedPointError("fixed-point export: integral increment not T_s * integrand")
        integrand, factor = nodes[w], nodes[c].lo
        target = self.accumulator_frac(integrand.frac, factor)
        headroom = 62 - math.ceil(math.log2(integrand.magnitude * 2.0**integrand.frac + 1.0))
        bits = max(8, min(30, headroom))
        gain = factor * 2.0 ** (target - integrand.frac)
        shift = bits - 1 - math.floor(math.log2(abs(gain)))
        scale = round(gain * 2.0**shift)
        lo, hi = sorted((integrand.lo * factor, integrand.hi * factor))
        return self.add(
            op="wmulc",
            args=(operands[w],),
            frac=target,
            lo=lo,
            hi=hi,
            wide=True,
            value=(scale, shift),
        )

    def accumulator_frac(self, integrand_frac: int, factor: float) -> int:
        # One LSB of the integrand times T_s must be >= 2 LSB of the accumulator.
        return integrand_frac + math.ceil(math.log2(1.0 / abs(factor))) + 1

    def accumulate(self, op: str, operands: list[int], nodes: list[Node]) -> int:
        acc, inc = (0, 1) if nodes[0].op == "acc" else (1, 0)
        if op == "acc_sub" or nodes[acc].op != "acc" or nodes[inc].op != "wmulc":
            raise FixedPointError("fixed-point export: integral update not x + T_s * integrand")
        if self.strict and nodes[acc].frac != nodes[inc].frac:
            raise FixedPointError("fixed-point export: accumulator formats disagree")
        limit = round(nodes[acc].hi * 2.0 ** nodes[acc].frac)
        return self.add(
            op="accadd",
            args=(operands[acc], operands[inc]),
            frac=nodes[acc].frac,
            lo=nodes[acc].lo,
            hi=nodes[acc].hi,
            wide=True,
            value=(limit,),
        )
