"""Lowering of the operations that run-time parameters bring: divisions, roots, clamps, sat.

:class:`RuntimeOps` is a part of the builder of :mod:`.program`, used for the setup
``q = setup(p)`` and the step of an export with run-time parameters (:mod:`.parameters`):

* ``div`` (``a / d``; ``inv`` is ``1 / d``): ``d``'s range must be positive (gains and
  model constants are); the quotient ``a 2^k / d`` with ``k = frac_q + frac_d - frac_a``
  is formed in int64 and rounded half away from zero: within half an LSB of its format.
* ``sqrt`` of a non-negative range: ``floor(sqrt(a 2^(2 frac_r - frac_a)))``, an integer
  square root in 64 bits (``fx_isqrt``): within one LSB.
* ``vmin``/``vmax``: ``fmin``/``fmax`` of two run-time values (the voltage clamp at
  ``+-p[voltage_limit]``): both aligned exactly in int64 to the finest of the formats,
  compared, and the result rounded to its own format.
* ``satmul``: ``sat(s q)`` of eq. (52) with ``q = 1/Phi`` from ``st->q``: the product of
  the two int32 is exact in int64 (it cannot overflow) and is compared with ``+-1`` in
  its own format before the shift to Q30. Where it fits (``value = (k, S0, m, variant)``), the C
  compares ``s`` itself first: ``|s| >= S0 = ceil(2^(k+30) / q_min)`` is outside the
  layer for every ``q`` of the box, and inside it the product is ``fx_mul_T(s 2^m, q)``
  (``T = k + m``, :func:`_layer_test`) clamped to ``+-1``: the same integer (rounding is
  monotone), with no 64-bit multiply on a Cortex-M0.
* ``vmin``/``vmax`` in the C compare the coarser operand with the finer one floored to
  its format, in int32: the same choice as the int64 alignment (``.emit``).

Divisions and roots only occur in the setup, which ``set_parameters`` runs once; the
step divides by nothing.
"""

from __future__ import annotations

import math

from omni_toolbox.codegen.fixed.lowering.nodes import INT32_MAX, Node, bits, frac_for, interval
from omni_toolbox.codegen.fixed.lowering.products import halves_variant
from omni_toolbox.exceptions import FixedPointError

__all__ = ["RUNTIME_OPS", "RuntimeOps"]

RUNTIME_OPS = frozenset({"inv", "div", "sqrt", "satmul"})
"""Raw operations lowered here (besides clamps of two run-time values)."""

_WIDE = 62  # magnitude bits an int64 intermediate may use


class RuntimeOps:
    """Lowering of :data:`RUNTIME_OPS` and of clamps of two run-time values."""

    nodes: list[Node]

    def add(self, **kwargs: object) -> int:  # pragma: no cover - provided by the builder
        raise NotImplementedError

    def constant(self, value: float) -> int:  # pragma: no cover - provided by the builder
        raise NotImplementedError

    def runtime(self, op: str, operands: list[int], nodes: list[Node]) -> int:
        """Lower ``op`` (one of :data:`RUNTIME_OPS`)."""
        if op == "inv":
            one = self.constant(1.0)
            return self.division([one, operands[0]], [self.nodes[one], nodes[0]])
        if op == "div":
            return self.division(operands, nodes)
        if op == "sqrt":
            return self.square_root(operands, nodes)
        return self.saturation_product(operands, nodes)

    def division(self, operands: list[int], nodes: list[Node]) -> int:
        a, d = nodes
        if not d.lo > 0.0:
            raise FixedPointError(
                f"fixed-point export: a division by a value of range [{d.lo:g}, {d.hi:g}];"
                " expected a positive range (give parameter ranges above 0)"
            )
        if d.lo * 2.0**d.frac < 2.0:
            raise FixedPointError(
                f"fixed-point export: a divisor of range [{d.lo:g}, {d.hi:g}] too wide for one"
                " format (its smallest value would round to 0)"
            )
        quotients = (a.lo / d.lo, a.lo / d.hi, a.hi / d.lo, a.hi / d.hi)
        lo, hi = min(quotients), max(quotients)
        frac = frac_for(max(abs(lo), abs(hi)))
        k = frac + d.frac - a.frac
        if (k >= 0 and bits(a) + k > _WIDE) or (k < 0 and bits(d) - k > _WIDE):
            raise FixedPointError("fixed-point export: a quotient whose scaling overflows int64")
        return self.add(op="div", args=tuple(operands), frac=frac, lo=lo, hi=hi, value=(k,))

    def square_root(self, operands: list[int], nodes: list[Node]) -> int:
        a = nodes[0]
        if a.lo < 0.0:
            raise FixedPointError(
                f"fixed-point export: a square root of a range [{a.lo:g}, {a.hi:g}] below 0"
            )
        lo, hi = math.sqrt(a.lo), math.sqrt(a.hi)
        frac = frac_for(hi)
        k = 2 * frac - a.frac
        if k < 0 or bits(a) + k > _WIDE:
            raise FixedPointError("fixed-point export: a square root whose scaling overflows")
        return self.add(op="sqrt", args=tuple(operands), frac=frac, lo=lo, hi=hi, value=(k,))

    def runtime_clamp(self, op: str, operands: list[int], nodes: list[Node]) -> int:
        lo, hi = interval(op, nodes)
        frac = frac_for(max(abs(lo), abs(hi)))
        top = max(nodes[0].frac, nodes[1].frac, frac)
        if any(top - n.frac + bits(n) > _WIDE for n in nodes):
            raise FixedPointError("fixed-point export: a clamp whose alignment overflows int64")
        return self.add(
            op="v" + op[1:], args=tuple(operands), frac=frac, lo=lo, hi=hi, value=(top,)
        )

    def saturation_product(self, operands: list[int], nodes: list[Node]) -> int:
        s, q = nodes
        shift = s.frac + q.frac - 30
        if not q.lo > 0.0 or shift < 1 or shift + 30 > _WIDE:
            raise FixedPointError(
                f"fixed-point export: sat(s/Phi) with 1/Phi in [{q.lo:g}, {q.hi:g}]; expected a"
                " positive range of Phi"
            )
        return self.add(
            op="satmul",
            args=tuple(operands),
            frac=30,
            lo=-1.0,
            hi=1.0,
            value=(shift, *_layer_test(q, shift)),
        )


# A slack (LSB) on the integers q takes: its range is that of the exact setup, and the
# setup's roundings may carry it a few LSB past the ends.
_Q_SLACK = 16


def _layer_test(q: Node, shift: int) -> tuple[int, ...]:
    """``(S0, m, variant)`` of the pre-compared form of ``satmul`` (module docstring), or ``()``.

    The product inside the layer is ``fx_mul_T(s 2^m, q)`` with ``T = shift + m`` one of
    30, 29 (the shifts most products of a step use: no other helper) and ``shift`` itself
    where ``|s| 2^m`` and the halves fit; the first with the one-word middle term
    (:func:`~.products.halves_variant`), else the first that fits."""
    q_min = math.floor(q.lo * 2.0**q.frac) - _Q_SLACK
    q_max = math.ceil(q.hi * 2.0**q.frac) + _Q_SLACK
    if q_min < 1:
        return ()
    s0 = -(-(1 << (shift + 30)) // q_min)
    found = []
    for target in (30, 29, shift):
        m = target - shift
        top = (s0 - 1) * (1 << max(m, 0))
        variant = halves_variant(top, q_max, target) if m >= 0 and top < INT32_MAX else 0
        if variant:
            found.append((s0, m, variant))
    # The one-word middle term where any target has it (fewer instructions), else the first.
    return max(found, key=lambda option: option[2], default=())
