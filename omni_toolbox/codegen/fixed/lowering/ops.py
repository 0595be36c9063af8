"""The operations of a fixed-point program: each one's integer evaluation and its C, side by side.

:data:`OPERATIONS` maps every ``Node.op`` (:class:`~.nodes.Node`) to an :class:`Operation`:
its :meth:`~Operation.model` computes the node's integers in NumPy ``int64`` exactly as
its :meth:`~Operation.c` text computes them in C99 (``int32_t`` values, ``int64_t``
products, two's-complement wraps, ``>>`` an arithmetic shift), and its
:meth:`~Operation.exact` states the real value those integers round. :mod:`.model` runs the
``model`` (:func:`~.model.run`) or the ``exact`` (:func:`~.model.exact`) of every node,
:mod:`.emit` writes the ``c``; neither names an operation.

The rounding of every right shift is defined once, by :func:`rounding_bias`: ``(v + b) >>
k`` with ``b = 2^(k-1)``, round half up. :func:`rshift` (NumPy) and :func:`round_shift` (C)
apply it, so do the split products here, the ``fx_mul`` helpers (:mod:`.helpers`) and the
proof that their halves fit (:mod:`.products`). The division of the setup rounds half away
from zero (``fx_div``, :class:`Div`), the square root floors (``fx_isqrt``, :class:`Sqrt`),
each stated with its operation. ``tests/omni_toolbox/test_codegen_fixed_bias.py`` sees a
change of :func:`rounding_bias` (a floor: ``return 0``) in the mean error of the outputs.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.fixed.lowering import trig
from omni_toolbox.codegen.fixed.lowering.nodes import Node, sum_plan

__all__ = [
    "ONE_Q30",
    "OPERATIONS",
    "Operation",
    "Run",
    "Trig",
    "literal",
    "mul_call",
    "operation",
    "output_c",
    "output_model",
    "picks_first",
    "round_shift",
    "rounding_bias",
    "rounding_text",
    "rshift",
    "split_product",
    "split_product_c",
    "sqrt_bounds",
    "wrap32",
]

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]

ONE_Q30 = 1 << 30
"""1 in Q30: the saturations' ends."""

_INT32 = 2**31


# --- The rounding ------------------------------------------------------------------------


def rounding_bias(k: int) -> int:
    """What a rounding right shift by ``k > 0`` adds first: ``2^(k-1)``, round half up.

    ``(v + rounding_bias(k)) >> k`` is ``v / 2^k`` rounded to nearest, ties towards
    +infinity. The one definition of the program's rounding (module docstring); ``return
    0`` makes every shift a floor, in the model and the C alike."""
    return 1 << (k - 1)


def rounding_text(quotient: str) -> str:
    """How a C comment states the rounding of ``quotient`` (``a b / 2^S``)."""
    if rounding_bias(1):
        return f"round({quotient}), exactly (ties up)"
    return f"floor({quotient}), exactly"


def literal(value: int, wide: bool = False) -> str:
    """C of the integer ``value``: ``INT64_C(v)`` where ``wide`` or beyond int32."""
    if wide or abs(value) > 2**31 - 1:
        return f"INT64_C({value})"
    return f"({value})" if value < 0 else str(value)


def rshift(value: IntArray, k: int) -> IntArray:
    """``value 2^-k`` rounded (:func:`rounding_bias`) for ``k > 0``, ``value 2^-k`` exactly
    otherwise."""
    if k > 0:
        return (value + rounding_bias(k)) >> k
    return value * (1 << -k)


def round_shift(expr: str, k: int, wide: bool = False) -> str:
    """C of :func:`rshift`: ``(expr + bias) >> k`` (``k > 0``) or ``expr * 2^-k``."""
    if k == 0:
        return expr
    if k > 0:
        return f"(({expr} + {literal(rounding_bias(k), wide)}) >> {k})"
    return f"({expr} * {literal(1 << -k, wide)})"


def split_product(a: IntArray, k: int, shift: int, sign: int) -> IntArray:
    """``sign round(a k / 2^shift)`` as the C computes it in 32 bits (``a`` split in two)."""
    split = min(shift, 16)
    high, low = (a >> split) * k, (a & ((1 << split) - 1)) * k
    return sign * ((high + ((low + rounding_bias(shift)) >> split)) >> (shift - split))


def split_product_c(a: str, k: int, shift: int, sign: int) -> str:
    """C of :func:`split_product`: ``a`` split at ``min(shift, 16)`` bits, each half times
    ``k`` in 32 bits (the low one unsigned)."""
    split = min(shift, 16)
    high = f"({a} >> {split}) * {literal(k)}"
    low = f"((uint32_t) {a} & {(1 << split) - 1}u) * {literal(k)}u"
    inner = f"(int32_t) (({low} + {rounding_bias(shift)}u) >> {split})"
    total = f"({high} + {inner})"
    total = total if shift == split else f"({total} >> {shift - split})"
    return total if sign > 0 else f"-{total}"


def wrap32(value: IntArray) -> IntArray:
    """``(int32_t)(uint32_t)value``: two's complement wrap to 32 bits."""
    return ((value + _INT32) & 0xFFFFFFFF) - _INT32


def output_model(value: IntArray, node: Node, frac: int) -> IntArray:
    """An output element: ``node``'s integers in Q ``frac``."""
    return rshift(value, node.frac - frac)


def output_c(name: str, node: Node, frac: int) -> str:
    """C of :func:`output_model` (an int64 node narrowed to int32 after the shift)."""
    if node.wide and node.frac != frac:
        return f"(int32_t) {round_shift(name, node.frac - frac, True)}"
    return round_shift(name, node.frac - frac)


def mul_call(shift: int, variant: int, a: str, b: str) -> str:
    """C of the call of the ``fx_mul`` of ``variant`` (:func:`~.products.halves_variant`)."""
    return f"fx_mul{'31' if variant == 2 else ''}_{shift}({a}, {b})"


def sqrt_bounds(frac: int, lo: float, hi: float) -> tuple[int, int]:
    """``[lo, hi]`` of ``fx_isqrt``'s result for a root of range ``[lo, hi]`` in Q ``frac``:
    one count wider each way than the range (its float ends may round)."""
    return max(0, math.floor(lo * 2.0**frac) - 1), min(2**31 - 1, math.ceil(hi * 2.0**frac) + 1)


def _sum(x: list[IntArray], f: list[int], plan: tuple[int, int, int], sign: int) -> IntArray:
    """The two operands rounded by ``pre``, aligned to ``top`` in int64, summed."""
    pre_a, pre_b, top = plan
    a, b = rshift(x[0], pre_a), rshift(x[1], pre_b)
    return a * (1 << (top - f[0] + pre_a)) + sign * (b * (1 << (top - f[1] + pre_b)))


def _sum_c(a: list[str], f: list[int], plan: tuple[int, int, int], sign: str) -> str:
    """C of :func:`_sum`."""
    pre_a, pre_b, top = plan
    terms = []
    for name, frac, pre in ((a[0], f[0], pre_a), (a[1], f[1], pre_b)):
        value = round_shift(name, pre) if pre else name
        terms.append(f"(int64_t) {value} * {literal(1 << (top - frac + pre), True)}")
    return f"{terms[0]} {sign} {terms[1]}"


def picks_first(op: str, a: list[str], f: list[int]) -> str:
    """C of ``x 2^-fx < y 2^-fy`` (vmin) or ``>`` (vmax) in int32, exactly.

    With ``d = |fx - fy|``: the coarser operand is compared with the finer one floored to
    its format (``x 2^d > y`` iff ``x > y >> d``; ``x 2^d < y`` iff ``x <= (y - 1) >> d``),
    as the model's int64 alignment compares them (no 64-bit compare on a Cortex-M0). A
    shift of 31 floors every int32 as any longer one would (and longer ones are undefined)."""
    (x, y), (fx, fy) = a, f
    d = min(abs(fx - fy), 31)
    if d == 0:
        return f"{x} {'<' if op == 'vmin' else '>'} {y}"
    if fx < fy:  # x coarser
        return f"{x} > ({y} >> {d})" if op == "vmax" else f"{x} <= (({y} - 1) >> {d})"
    return f"(({x} - 1) >> {d}) >= {y}" if op == "vmax" else f"({x} >> {d}) < {y}"


# --- The table -----------------------------------------------------------------------------


@dataclass
class Run:
    """What a node's :meth:`Operation.model` reads besides its operands: the batch's input
    arrays (name -> ``(n, size)``), ``cos``/``sin`` of its heading (Q30, or None), and the
    counts of intended events (saturations, clamps) it adds to."""

    inputs: Mapping[str, IntArray]
    sincos: tuple[IntArray, IntArray] | None = None
    intended: Counter[str] = field(default_factory=Counter)

    @property
    def size(self) -> int:
        """Rows of the batch."""
        return len(next(iter(self.inputs.values())))


class Operation:
    """One operation: :meth:`model` (NumPy) and :meth:`c` (C text) of the same integers, and
    :meth:`exact`, the real value they round.

    ``x`` (model) and ``a`` (C) are the operands, integers or C names, ``f`` their fraction
    bits. Class attributes say where the C places it: ``stage`` ``"read"`` (read before the
    checks), ``"check"`` (declared right after them) or ``"arithmetic"``; ``alias`` (no
    declaration: the value is the C expression itself); ``recorded`` (the model counts its
    values outside the analysed range or int32, :mod:`.model`).
    """

    stage: ClassVar[str] = "arithmetic"
    alias: ClassVar[bool] = False
    recorded: ClassVar[bool] = True

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        """The node's integers over the batch."""
        raise NotImplementedError

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        """What :meth:`model` rounds: the node's value in real arithmetic (float64, in units
        of its format) of real operands; the same saturations and clamps, no rounding."""
        raise NotImplementedError

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        """The C expression of the node's value."""
        raise NotImplementedError

    def statements(self, node: Node, a: list[str], f: list[int], comment: str) -> list[str]:
        """The C lines that declare the node's value ``n<id>``."""
        ctype = "int64_t" if node.wide else "int32_t"
        return [f"  const {ctype} n{node.id} = {self.c(node, a, f)};  /* {comment} */"]

    def checked(self, node: Node, value: IntArray, x: list[IntArray]) -> IntArray:
        """Model: the integers compared with ``node.limit`` (its value)."""
        return value

    def check(self, node: Node, a: list[str], f: list[int], comment: str) -> tuple[list[str], str]:
        """C of the check of a node with a limit: the lines before the test, the tested value."""
        return [], f"n{node.id}"


OPERATIONS: dict[str, Operation] = {}
"""``Node.op`` -> its :class:`Operation`."""


def operation(op: str) -> Operation:
    """The :class:`Operation` of ``op``; ValueError for an unknown one."""
    try:
        return OPERATIONS[op]
    except KeyError:
        raise ValueError(f"unknown fixed-point operation {op!r}") from None


def _table(*ops: str) -> Callable[[type[Operation]], type[Operation]]:
    def register(cls: type[Operation]) -> type[Operation]:
        for op in ops:
            OPERATIONS[op] = cls()
        return cls

    return register


@_table("input", "angle", "acc")
class Read(Operation):
    """An element of an input array (``where``); its C operand is the source expression."""

    stage = "read"

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        array, element = node.where  # type: ignore[misc]
        return run.inputs[array][:, element]

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        array, element = node.where  # type: ignore[misc]
        return run.inputs[array][:, element].astype(np.float64)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        return a[0]

    def statements(self, node: Node, a: list[str], f: list[int], comment: str) -> list[str]:
        array, element = node.where  # type: ignore[misc]
        ctype = "int64_t" if node.wide else "int32_t"
        return [f"  const {ctype} n{node.id} = {a[0]};  /* {array}[{element}]: {comment} */"]


@_table("const")
class Const(Operation):
    """An integer constant (``value[0]``): a literal in the C."""

    stage = "read"
    alias = True

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        return np.full(run.size, node.value[0], dtype=np.int64)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        return np.full(run.size, float(node.value[0]))

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        return literal(node.value[0])


@_table("err")
class Err(Operation):
    """``ref - pose`` of two accepted positions: exact in int32, no wrap."""

    stage = "check"
    recorded = False

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        return x[0] - x[1]

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        return x[0] - x[1]

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        return f"{a[0]} - {a[1]}"

    def statements(self, node: Node, a: list[str], f: list[int], comment: str) -> list[str]:
        return [f"  const int32_t n{node.id} = {self.c(node, a, f)};  /* error, {comment} */"]

    def check(self, node: Node, a: list[str], f: list[int], comment: str) -> tuple[list[str], str]:
        return [], f"({self.c(node, a, f)})"


@_table("angerr")
class AngErr(Operation):
    """The heading error: the difference of two binary angles wrapped to int32 (checked),
    times ``scale``, shifted (``value = (scale, shift, halves)``: the same integer in int64
    or by an ``fx_mul``)."""

    recorded = False

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        scale, shift = node.value[:2]
        return rshift(wrap32(x[0] - x[1]) * scale, shift)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        scale, shift = node.value[:2]
        d = wrap32(x[0].astype(np.int64) - x[1].astype(np.int64))  # of two exact inputs
        return d.astype(np.float64) * (scale / 2.0**shift)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        scale, shift, halves = node.value
        if halves:
            return mul_call(shift, halves, f"d{node.id}", literal(scale))
        product = f"(int64_t) d{node.id} * {literal(scale)}"
        return f"(int32_t) {round_shift(product, shift, True)}"

    def checked(self, node: Node, value: IntArray, x: list[IntArray]) -> IntArray:
        return wrap32(x[0] - x[1])

    def check(self, node: Node, a: list[str], f: list[int], comment: str) -> tuple[list[str], str]:
        # The difference modulo 2^32 as a signed value, without relying on the
        # implementation-defined conversion of a uint32_t above INT32_MAX (so that a
        # static analysis checking every signed conversion proves it): GCC makes it
        # the one subtraction the plain conversion is.
        w, d = f"w{node.id}", f"d{node.id}"
        return [
            f"  const uint32_t {w} = (uint32_t) {a[0]} - (uint32_t) {a[1]};"
            "  /* wrapped heading error, binary angle */",
            f"  const int32_t {d} = {w} < 0x80000000u ? (int32_t) {w} : -(int32_t) ~{w} - 1;",
        ], d


@_table("cos", "sin")
class Trig(Operation):
    """cos or sin (Q30) of the heading: both from one :func:`.trig.sincos` (model,
    :meth:`sincos`) or one ``fx_sincos`` call (C, :meth:`sincos_c`)."""

    alias = True

    @staticmethod
    def sincos(
        nodes: tuple[Node, ...], inputs: Mapping[str, IntArray]
    ) -> tuple[IntArray, IntArray] | None:
        """Model: cos and sin of the angle the ``cos``/``sin`` nodes read, or None."""
        angle = next((n for n in nodes if n.op in ("cos", "sin")), None)
        if angle is None:
            return None
        array, element = nodes[angle.args[0]].where  # type: ignore[misc]
        return trig.sincos(inputs[array][:, element], angle.value[0])

    @staticmethod
    def sincos_c(nodes: tuple[Node, ...], name: dict[int, str], live: set[int]) -> list[str]:
        """C: the declarations and the ``fx_sincos`` call where a live node needs them."""
        if not any(n.op in ("cos", "sin") and n.id in live for n in nodes):
            return []
        angle = next(n for n in nodes if n.op in ("cos", "sin"))
        return [
            "  int32_t fx_cos, fx_sin;",
            f"  fx_sincos({name[angle.args[0]]}, &fx_cos, &fx_sin);",
        ]

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        assert run.sincos is not None
        return run.sincos[0] if node.op == "cos" else run.sincos[1]

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        assert run.sincos is not None  # the table's values: its error is trig's
        return (run.sincos[0] if node.op == "cos" else run.sincos[1]).astype(np.float64)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        return f"fx_{node.op}"


@_table("view")
class View(Operation):
    """An int64 accumulator narrowed to int32 (``value[0]`` bits shifted out)."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        return rshift(x[0], node.value[0])

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        return x[0] / 2.0 ** node.value[0]

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        return f"(int32_t) {round_shift(a[0], node.value[0], True)}"


@_table("mul")
class Mul(Operation):
    """The exact rounded product of two int32: in int64, or ``fx_mul_S`` (``value = (S,
    variant)``, :mod:`.helpers`) where it may form it from 16-bit halves."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        return rshift(x[0] * x[1], f[0] + f[1] - node.frac)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        return x[0] * x[1] / 2.0 ** (f[0] + f[1] - node.frac)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        if node.value:
            return mul_call(node.value[0], node.value[1], a[0], a[1])
        product = f"(int64_t) {a[0]} * {a[1]}"
        return f"(int32_t) {round_shift(product, f[0] + f[1] - node.frac, True)}"


@_table("mulk")
class MulK(Operation):
    """The operand rounded by ``ra`` bits, times a short constant ``k``, rounded by
    ``shift`` (``value = (k, ra, shift)``), in 32 bits."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        k, ra, shift = node.value
        return rshift(rshift(x[0], ra) * k, shift)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        k, ra, shift = node.value
        return x[0] * (k / 2.0 ** (ra + shift))

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        k, ra, shift = node.value
        return round_shift(f"({round_shift(a[0], ra)} * {literal(k)})", shift)


@_table("mulks")
class MulKS(Operation):
    """``sign round(a k / 2^shift)`` with ``a`` split in two (``value = (k, shift, sign)``)."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        return split_product(x[0], *node.value)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        k, shift, sign = node.value
        return x[0] * (sign * k / 2.0**shift)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        return split_product_c(a[0], *node.value)


@_table("mulsr")
class MulSR(Operation):
    """cos/sin cut to Q15 (or a coefficient cut to 15 bits), times a value split in 16-bit
    halves (``value = (shift, cut)``, ``cut`` 15 if absent)."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        shift, cut = (*node.value, 15)[:2]
        t = rshift(x[0], cut)
        high, low = (x[1] >> 16) * t, (x[1] & 0xFFFF) * t
        if shift >= 16:
            return rshift(high + ((low + rounding_bias(16)) >> 16), shift - 16)
        return high * (1 << (16 - shift)) + ((low + rounding_bias(shift)) >> shift)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        shift, cut = (*node.value, 15)[:2]
        return x[0] * x[1] / 2.0 ** (cut + shift)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        shift, cut = (*node.value, 15)[:2]
        t = round_shift(a[0], cut)
        high = f"({a[1]} >> 16) * {t}"
        low = f"(int32_t) ((uint32_t) {a[1]} & 0xFFFFu) * {t}"
        if shift >= 16:
            return round_shift(f"({high} + (({low} + {rounding_bias(16)}) >> 16))", shift - 16)
        return f"{high} * {1 << (16 - shift)} + (({low} + {rounding_bias(shift)}) >> {shift})"


@_table("mul16")
class Mul16(Operation):
    """Two operands rounded to 16 bits (``ra``, ``rb``), multiplied in 32, rounded by
    ``shift`` (``value = (ra, rb, shift)``)."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        ra, rb, shift = node.value
        return rshift(rshift(x[0], ra) * rshift(x[1], rb), shift)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        ra, rb, shift = node.value
        return x[0] * x[1] / 2.0 ** (ra + rb + shift)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        ra, rb, shift = node.value
        return round_shift(f"({round_shift(a[0], ra)} * {round_shift(a[1], rb)})", shift)


@_table("add", "sub")
class AddSub(Operation):
    """A sum or difference: both operands rounded to the result's format in int32 where
    each is at most 30 bits finer, else aligned in int64 (:func:`~.nodes.sum_plan`)."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        sign = 1 if node.op == "add" else -1
        ka, kb = f[0] - node.frac, f[1] - node.frac
        if 0 <= ka <= 30 and 0 <= kb <= 30:
            return rshift(x[0], ka) + sign * rshift(x[1], kb)
        plan = sum_plan(node.frac + 30, f[0], f[1])
        return rshift(_sum(x, f, plan, sign), plan[2] - node.frac)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        sign = 1 if node.op == "add" else -1
        return x[0] * 2.0 ** (node.frac - f[0]) + sign * x[1] * 2.0 ** (node.frac - f[1])

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        sign = "+" if node.op == "add" else "-"
        ka, kb = f[0] - node.frac, f[1] - node.frac
        if 0 <= ka <= 30 and 0 <= kb <= 30:
            return f"{round_shift(a[0], ka)} {sign} {round_shift(a[1], kb)}"
        plan = sum_plan(node.frac + 30, f[0], f[1])
        total = f"({_sum_c(a, f, plan, sign)})"
        return f"(int32_t) {round_shift(total, plan[2] - node.frac, True)}"


@_table("neg")
class Neg(Operation):
    """``-a``."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        return -x[0]

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        return -x[0]

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        return f"-{a[0]}"


@_table("twice")
class Twice(Operation):
    """``2 a``: the same integers, one fraction bit fewer (the C reuses the operand)."""

    alias = True

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        return x[0]

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        return x[0]

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        return a[0]


@_table("scale")
class Scale(Operation):
    """``+-a`` (``value[0]`` = +-1): a product by a power of two, the format takes it."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        return node.value[0] * x[0]

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        return node.value[0] * x[0]

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        return a[0] if node.value[0] > 0 else f"-{a[0]}"


@_table("fmin", "fmax")
class Clamp(Operation):
    """``fmin``/``fmax`` with a constant (``value[0]``, in the operand's format)."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        c = node.value[0]
        active = x[0] > c if node.op == "fmin" else x[0] < c
        run.intended[f"clamp {node.op}"] += int(np.count_nonzero(active))
        return np.minimum(x[0], c) if node.op == "fmin" else np.maximum(x[0], c)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        c = float(node.value[0])
        return np.minimum(x[0], c) if node.op == "fmin" else np.maximum(x[0], c)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        c = literal(node.value[0])
        compare = "<" if node.op == "fmin" else ">"
        return f"{a[0]} {compare} {c} ? {a[0]} : {c}"


@_table("satdiv")
class SatDiv(Operation):
    """``sat(s/Phi)`` in Q30 with a constant ``Phi``: ``s`` compared with ``+-phi`` in its
    own format, inside the layer ``s (1/Phi)`` (``value = (phi, k, shift, _)``: a split
    product; ``(phi, shift)``: times the second operand in int64)."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        s = x[0]
        if len(node.value) == 4:
            phi, k, shift, _ = node.value
            inside = split_product(s, k, shift, 1)
        else:
            phi, shift = node.value
            inside = rshift(s * x[1], shift)
        run.intended["sat(s/Phi)"] += int(np.count_nonzero(np.abs(s) >= phi))
        return np.where(s >= phi, ONE_Q30, np.where(s <= -phi, -ONE_Q30, inside))

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        s, phi = x[0], node.value[0]
        if len(node.value) == 4:
            inside = s * (node.value[1] / 2.0 ** node.value[2])
        else:
            inside = s * x[1] / 2.0 ** node.value[1]
        return np.where(s >= phi, ONE_Q30, np.where(s <= -phi, -ONE_Q30, inside))

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        if len(node.value) == 4:
            phi, k, shift, _ = node.value
            inside = split_product_c(a[0], k, shift, 1)
        else:
            phi, shift = node.value
            inside = f"(int32_t) {round_shift(f'(int64_t) {a[0]} * {a[1]}', shift, True)}"
        return f"{a[0]} >= {phi} ? {ONE_Q30} : ({a[0]} <= -{phi} ? -{ONE_Q30} : {inside})"


@_table("wadd", "wsub")
class WideSum(Operation):
    """An exact int64 sum or difference, aligned to at most ``value[0]`` fraction bits."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        plan = sum_plan(node.value[0], f[0], f[1])
        return _sum(x, f, plan, 1 if node.op == "wadd" else -1)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        top = sum_plan(node.value[0], f[0], f[1])[2]
        sign = 1 if node.op == "wadd" else -1
        return x[0] * 2.0 ** (top - f[0]) + sign * x[1] * 2.0 ** (top - f[1])

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        plan = sum_plan(node.value[0], f[0], f[1])
        return _sum_c(a, f, plan, "+" if node.op == "wadd" else "-")


@_table("wmulc")
class WideMulC(Operation):
    """An int32 times a constant in int64, rounded by ``shift`` (``value = (scale, shift)``)."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        scale, shift = node.value
        return rshift(x[0] * scale, shift)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        scale, shift = node.value
        return x[0] * (scale / 2.0**shift)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        scale, shift = node.value
        return round_shift(f"{a[0]} * {literal(scale, True)}", shift, True)


@_table("accadd")
class AccAdd(Operation):
    """The accumulator update in int64, saturated at ``+-value[0]``."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        limit = node.value[0]
        total = x[0] + x[1]
        run.intended["integral bound"] += int(np.count_nonzero(np.abs(total) > limit))
        return np.clip(total, -limit, limit)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        limit = float(node.value[0])
        return np.clip(x[0] + x[1], -limit, limit)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        return f"{a[0]} + {a[1]}"

    def statements(self, node: Node, a: list[str], f: list[int], comment: str) -> list[str]:
        n, limit = f"n{node.id}", literal(node.value[0], True)
        return [
            f"  int64_t {n} = {self.c(node, a, f)};  /* {comment} */",
            f"  if ({n} > {limit}) {n} = {limit}; else if ({n} < -{limit}) {n} = -{limit};",
        ]


# --- Operations of run-time parameters (.runtime_ops) ---------------------------------------


@_table("div")
class Div(Operation):
    """``num 2^k / den`` (``k = value[0]``; ``den > 0``) rounded half away from zero, in
    int64: ``fx_div`` (:attr:`helper`, one copy per export)."""

    helper: ClassVar[str] = """
/* round(num / den) for den > 0, halves away from zero (C99 division truncates).
   One copy, not one per call: each inlined 64-bit division costs about 60 bytes. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static int32_t fx_div(int64_t num, int64_t den) {
  const int64_t half = den / 2;
  return (int32_t) (num >= 0 ? (num + half) / den : -((-num + half) / den));
}
"""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        k = node.value[0]
        num, den = (x[0] * (1 << k), x[1]) if k >= 0 else (x[0], x[1] * (1 << -k))
        half = den >> 1  # den > 0: C's den / 2
        return np.where(num >= 0, (num + half) // den, -((-num + half) // den))

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        return x[0] * 2.0 ** node.value[0] / x[1]

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        k = node.value[0]
        num, den = f"(int64_t) {a[0]}", f"(int64_t) {a[1]}"
        if k >= 0:
            num = _widened(a[0], k)
        else:
            den = _widened(a[1], -k)
        return f"fx_div({num}, {den})"


def _widened(name: str, k: int) -> str:
    """C of ``name * 2^k`` in int64 (``k >= 0``)."""
    return f"(int64_t) {name}" if k == 0 else f"((int64_t) {name} * {literal(1 << k, True)})"


@_table("sqrt")
class Sqrt(Operation):
    """``floor(sqrt(max(a, 0) 2^k))`` (``k = value[0]``) within :func:`sqrt_bounds`:
    ``fx_isqrt`` (:attr:`helper`)."""

    helper: ClassVar[str] = """
/* floor(sqrt(m)), bit by bit (one copy, as fx_div), within [lo, hi]: the range the export's
   analysis gives the root, which an accepted p never leaves (the clamp states it for a
   static analysis, whose intervals cannot follow the bits of the loop). */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static int32_t fx_isqrt(uint64_t m, int32_t lo, int32_t hi) {
  uint64_t root = 0, bit = UINT64_C(1) << 62;
  while (bit > m) bit >>= 2;
  while (bit != 0) {
    if (m >= root + bit) {
      m -= root + bit;
      root = (root >> 1) + bit;
    } else {
      root >>= 1;
    }
    bit >>= 2;
  }
  return root < (uint64_t) lo ? lo : (root > (uint64_t) hi ? hi : (int32_t) root);
}
"""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        radicand = np.maximum(x[0], 0) * (1 << node.value[0])
        root = np.array([math.isqrt(int(v)) for v in radicand], dtype=np.int64)
        return np.clip(root, *sqrt_bounds(node.frac, node.lo, node.hi))

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        root = np.sqrt(np.maximum(x[0], 0.0) * 2.0 ** node.value[0])
        return np.clip(root, *sqrt_bounds(node.frac, node.lo, node.hi))

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        lo, hi = sqrt_bounds(node.frac, node.lo, node.hi)
        radicand = f"(uint64_t) ({a[0]} > 0 ? {a[0]} : 0) * UINT64_C({1 << node.value[0]})"
        return f"fx_isqrt({radicand}, {lo}, {hi})"


@_table("vmin", "vmax")
class RuntimeClamp(Operation):
    """``fmin``/``fmax`` of two run-time values: aligned exactly to ``value[0]`` fraction
    bits in int64 (the C compares in int32, :func:`picks_first`), the result rounded to
    its own format."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        k = node.value[0]
        a, b = x[0] * (1 << (k - f[0])), x[1] * (1 << (k - f[1]))
        active = a > b if node.op == "vmin" else a < b
        run.intended[f"clamp {node.op}"] += int(np.count_nonzero(active))
        return rshift(np.minimum(a, b) if node.op == "vmin" else np.maximum(a, b), k - node.frac)

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        a, b = x[0] * 2.0 ** (node.frac - f[0]), x[1] * 2.0 ** (node.frac - f[1])
        return np.minimum(a, b) if node.op == "vmin" else np.maximum(a, b)

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        x, y = (round_shift(a[i], f[i] - node.frac) for i in (0, 1))
        return f"({picks_first(node.op, a, f)} ? {x} : {y})"


@_table("satmul")
class SatMul(Operation):
    """``sat(s q)`` in Q30 with ``q = 1/Phi`` a run-time value (:mod:`.runtime_ops`): the
    int64 product compared with ``+-1`` in its format, then shifted by ``k = value[0]``; or
    (``value = (k, S0, m, variant)``) ``s`` compared with ``+-S0`` first and, inside, an
    ``fx_mul_T(s 2^m, q)`` clamped to ``+-1``: the same integer either way."""

    def model(self, node: Node, x: list[IntArray], f: list[int], run: Run) -> IntArray:
        k = node.value[0]
        product = x[0] * x[1]  # two int32: exact in int64
        one = 1 << (k + 30)
        run.intended["sat(s/Phi)"] += int(np.count_nonzero(np.abs(product) >= one))
        inside = rshift(product, k)
        return np.where(product >= one, ONE_Q30, np.where(product <= -one, -ONE_Q30, inside))

    def exact(self, node: Node, x: list[FloatArray], f: list[int], run: Run) -> FloatArray:
        product, one = x[0] * x[1], 2.0 ** (node.value[0] + 30)
        inside = product / 2.0 ** node.value[0]
        return np.where(product >= one, ONE_Q30, np.where(product <= -one, -ONE_Q30, inside))

    def c(self, node: Node, a: list[str], f: list[int]) -> str:
        k = node.value[0]
        product = f"((int64_t) {a[0]} * {a[1]})"
        one = literal(1 << (k + 30), True)
        inside = f"(int32_t) {round_shift(product, k, True)}"
        return f"{product} >= {one} ? {ONE_Q30} : ({product} <= -{one} ? -{ONE_Q30} : {inside})"

    def statements(self, node: Node, a: list[str], f: list[int], comment: str) -> list[str]:
        if len(node.value) != 4:
            return super().statements(node, a, f, comment)
        # |s| >= S0: outside the layer for every q; inside, s q in 32 bits (runtime_ops).
        k, outside, m, variant = node.value
        (s, q), n, one = a, f"n{node.id}", ONE_Q30
        product = mul_call(k + m, variant, round_shift(s, -m), q)
        return [
            f"  int32_t {n} = {s} >= {outside} ? {one} : ({s} <= -{outside}"
            f" ? -{one} : {product});  /* {comment} */",
            f"  if ({n} > {one}) {n} = {one}; else if ({n} < -{one}) {n} = -{one};",
        ]
