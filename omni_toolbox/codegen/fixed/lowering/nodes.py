"""The nodes of a fixed-point program: :class:`Node`, :class:`Program`, format rules.

Shared by the lowering (:mod:`.program`), the C emitter (:mod:`.emit`) and the
bit-accurate model (:mod:`.model`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from omni_toolbox.exceptions import FixedPointError

__all__ = [
    "INPUT_ARRAYS",
    "INT32_MAX",
    "Node",
    "Program",
    "bits",
    "frac_for",
    "interval",
    "is_clamp_of",
    "short_constant",
    "sum_plan",
]

INPUT_ARRAYS = ("x", "pose", "velocity", "ref")
"""Input arrays of the step, in CasADi order (the reset has no ``x``)."""

INT32_MAX = 2**31 - 1
"""Largest int32."""


def frac_for(magnitude: float) -> int:
    """Fraction bits of an int32 holding ``|v| <= magnitude`` with one bit of headroom."""
    if magnitude <= 0.0 or not math.isfinite(magnitude):
        return 30
    return max(-16, min(60, 29 - math.floor(math.log2(magnitude))))


@dataclass(frozen=True)
class Node:
    """One value of the fixed-point program.

    ``op`` is one of: ``input`` (``where = (array, element)``), ``angle`` (a binary
    angle input), ``acc`` (an int64 accumulator of the state), ``view`` (an
    accumulator narrowed to int32), ``const``, ``err``/``angerr`` (a wrapped
    difference, checked against ``limit``), ``cos``/``sin``, ``mul`` (the exact rounded
    product; ``value = (s, variant)`` where ``fx_mul`` may form it from 16-bit halves,
    :func:`~.products.halves_variant`), ``add``,
    ``sub``, ``neg``, ``twice``, ``fmin``/``fmax`` (with a constant), ``satdiv``
    (``sat(s/Phi)`` in Q30), ``wadd``/``wsub`` (exact int64 sums), ``wmulc``
    (int64 times a constant), ``accadd`` (saturated accumulator update), ``mulsr``
    (cos/sin in Q15, or a run-time coefficient cut to 15 bits, ``value = (shift, cut)``,
    times a value split in 16-bit halves); with run-time
    parameters (:mod:`.runtime_ops`) ``div``, ``sqrt``, ``vmin``/``vmax`` (of two
    run-time values) and ``satmul`` (``sat(s q)`` with ``q = 1/Phi`` a run-time value).
    ``value`` holds the node's integer parameters (a constant, a limit).
    """

    id: int
    op: str
    args: tuple[int, ...]
    frac: int
    lo: float
    hi: float
    wide: bool = False
    value: tuple[int, ...] = ()
    where: tuple[str, int] | None = None
    limit: int | None = None

    @property
    def magnitude(self) -> float:
        """``max(|lo|, |hi|)``, SI."""
        return max(abs(self.lo), abs(self.hi))


@dataclass(frozen=True)
class Program:
    """A lowered fixed-point function: nodes in evaluation order and its outputs.

    ``outputs[name]`` lists ``(node id, frac)`` per element, ``frac`` the format the
    element is written in.
    """

    name: str
    nodes: tuple[Node, ...]
    outputs: dict[str, tuple[tuple[int, int], ...]] = field(default_factory=dict)

    def node(self, index: int) -> Node:
        """The node with id ``index``."""
        return self.nodes[index]

    def checked(self) -> tuple[Node, ...]:
        """The nodes whose value is tested against ``limit`` before any arithmetic."""
        return tuple(n for n in self.nodes if n.limit is not None)

    def count(self, *ops: str) -> int:
        """Number of nodes of the kinds ``ops``."""
        return sum(n.op in ops for n in self.nodes)


def bits(node: Node) -> int:
    """Magnitude bits of the integers of ``node`` (sign excluded)."""
    return math.ceil(math.log2(node.magnitude * 2.0**node.frac + 2.0))


def short_constant(value: float, *, max_bits: int = 12) -> tuple[int, int] | None:
    """``(k, j)`` with ``value = k 2^j``, ``k`` odd of at most ``max_bits`` bits, or None."""
    if value == 0.0 or not math.isfinite(value):
        return None
    numerator, denominator = float(value).as_integer_ratio()
    if denominator & (denominator - 1):
        return None
    j = -(denominator.bit_length() - 1)
    while numerator % 2 == 0:
        numerator //= 2
        j += 1
    if abs(numerator).bit_length() > max_bits:
        return None
    return numerator, j


_CLAMPS = ("fmin", "fmax", "vmin", "vmax")


def is_clamp_of(nodes: list[Node], clamped: int, original: int) -> bool:
    """``clamped`` is ``original`` through fmin/fmax only (their difference is the residual)."""
    node = nodes[clamped]
    if node.op not in _CLAMPS:
        return False
    while node.op in _CLAMPS:
        if node.args[0] == original:
            return True
        node = nodes[node.args[0]]
    return False


def sum_plan(cap: int, fa: int, fb: int) -> tuple[int, int, int]:
    """How an int64 sum aligns its operands: ``(pre_a, pre_b, top)``.

    An operand finer than ``cap`` fraction bits is first rounded to ``cap``
    (``pre`` bits, its part below is far under the result's LSB); both are then
    aligned to ``top``, the finer of the two.
    """
    pre_a, pre_b = max(0, fa - cap), max(0, fb - cap)
    return pre_a, pre_b, max(fa - pre_a, fb - pre_b)


def interval(op: str, nodes: list[Node]) -> tuple[float, float]:
    a = nodes[0]
    if op in ("neg",):
        return -a.hi, -a.lo
    if op == "twice":
        return 2.0 * a.lo, 2.0 * a.hi
    b = nodes[1]
    if op == "add":
        return a.lo + b.lo, a.hi + b.hi
    if op == "sub":
        return a.lo - b.hi, a.hi - b.lo
    if op == "mul":
        products = (a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi)
        return min(products), max(products)
    if op == "fmin":
        return min(a.lo, b.lo), min(a.hi, b.hi)
    if op == "fmax":
        return max(a.lo, b.lo), max(a.hi, b.hi)
    raise FixedPointError(f"fixed-point export: no interval rule for {op!r}")
