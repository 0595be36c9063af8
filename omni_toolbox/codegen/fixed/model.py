"""The bit-accurate model of the generated fixed-point program, in NumPy ``int64``.

:func:`run` executes a :class:`~.program.Program` on a batch: every node with the
integer operation the C emitter (:mod:`.emit`) writes for it, the same rounding
shifts, the same two's-complement wraps. The C and this model agree bit for bit
(a test compiles the C and compares 10,000 inputs). Each run also counts
**events**: a node outside its analysed range or outside ``int32`` (there should
be none), and the intended saturations (``sat(s/Phi)`` at +-1, the voltage
clamp, the accumulator bound) and input rejections.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.fixed import trig
from omni_toolbox.codegen.fixed.helpers import sqrt_bounds
from omni_toolbox.codegen.fixed.nodes import Node, Program, sum_plan

__all__ = ["Events", "rshift", "run", "split_product", "wrap32"]

IntArray = npt.NDArray[np.int64]

_INT32 = 2**31


def wrap32(value: IntArray) -> IntArray:
    """``(int32_t)(uint32_t)value``: two's complement wrap to 32 bits."""
    return ((value + _INT32) & 0xFFFFFFFF) - _INT32


def rshift(value: IntArray, k: int) -> IntArray:
    """``(value + 2^(k-1)) >> k`` for ``k > 0`` (round half up), ``value * 2^-k`` otherwise."""
    if k > 0:
        return (value + (1 << (k - 1))) >> k
    return value * (1 << -k)


def split_product(a: IntArray, k: int, shift: int, sign: int) -> IntArray:
    """``sign round(a k / 2^shift)`` as the C computes it in 32 bits (``a`` split in two)."""
    split = min(shift, 16)
    high, low = (a >> split) * k, (a & ((1 << split) - 1)) * k
    return sign * ((high + ((low + (1 << (shift - 1))) >> split)) >> (shift - split))


@dataclass
class Events:
    """Counts over a run: unintended (``range``, ``overflow``) and intended events."""

    range: Counter[str] = field(default_factory=Counter)
    overflow: Counter[str] = field(default_factory=Counter)
    intended: Counter[str] = field(default_factory=Counter)
    rejected: int = 0

    @property
    def unintended(self) -> int:
        """Nodes outside their analysed range or outside int32, summed over the batch."""
        return sum(self.range.values()) + sum(self.overflow.values())

    def merge(self, other: Events) -> None:
        """Add ``other``'s counts."""
        self.range.update(other.range)
        self.overflow.update(other.overflow)
        self.intended.update(other.intended)
        self.rejected += other.rejected


def _sum(node: Node, a: IntArray, b: IntArray, fa: int, fb: int, sign: int) -> IntArray:
    ka, kb = fa - node.frac, fb - node.frac
    if 0 <= ka <= 30 and 0 <= kb <= 30:
        return rshift(a, ka) + sign * rshift(b, kb)
    pre_a, pre_b, top = sum_plan(node.frac + 30, fa, fb)
    a, b = rshift(a, pre_a), rshift(b, pre_b)
    total = a * (1 << (top - fa + pre_a)) + sign * (b * (1 << (top - fb + pre_b)))
    return rshift(total, top - node.frac)


def _evaluate(node: Node, v: list[IntArray], nodes: tuple[Node, ...], inputs, events, sc):
    args = [v[a] for a in node.args]
    fr = [nodes[a].frac for a in node.args]
    op = node.op
    if op in ("input", "angle", "acc"):
        array, element = node.where  # type: ignore[misc]
        return inputs[array][:, element]
    if op == "const":
        return np.full(len(next(iter(inputs.values()))), node.value[0], dtype=np.int64)
    if op == "view":
        return rshift(args[0], node.value[0])
    if op == "err":
        return args[0] - args[1]  # the C forms it of accepted positions only: no wrap
    if op == "angerr":
        scale, shift = node.value[:2]  # the same integer from int64 or an fx_mul
        return rshift(wrap32(args[0] - args[1]) * scale, shift)
    if op in ("cos", "sin"):
        return sc[0] if op == "cos" else sc[1]
    if op == "mul":
        return rshift(args[0] * args[1], fr[0] + fr[1] - node.frac)
    if op == "mulk":
        k, ra, shift = node.value
        return rshift(rshift(args[0], ra) * k, shift)
    if op == "mulks":
        return split_product(args[0], *node.value)
    if op == "mulsr":
        shift, cut = (*node.value, 15)[:2]
        trig = rshift(args[0], cut)  # cos/sin Q30 -> Q15, or a coefficient cut to 15 bits
        high, low = (args[1] >> 16) * trig, (args[1] & 0xFFFF) * trig
        if shift >= 16:
            return rshift(high + ((low + (1 << 15)) >> 16), shift - 16)
        return high * (1 << (16 - shift)) + ((low + (1 << (shift - 1))) >> shift)
    if op == "mul16":
        ra, rb, shift = node.value
        return rshift(rshift(args[0], ra) * rshift(args[1], rb), shift)
    if op in ("add", "sub"):
        return _sum(node, args[0], args[1], fr[0], fr[1], 1 if op == "add" else -1)
    if op == "neg":
        return -args[0]
    if op == "twice":
        return args[0]
    if op == "scale":
        return node.value[0] * args[0]
    if op in ("fmin", "fmax"):
        c = node.value[0]
        active = args[0] > c if op == "fmin" else args[0] < c
        events.intended[f"clamp {op}"] += int(np.count_nonzero(active))
        return np.minimum(args[0], c) if op == "fmin" else np.maximum(args[0], c)
    if op == "satdiv":
        s = args[0]
        if len(node.value) == 4:
            phi, k, shift, _ = node.value
            inside = split_product(s, k, shift, 1)
        else:
            phi, shift = node.value
            inside = rshift(s * args[1], shift)
        events.intended["sat(s/Phi)"] += int(np.count_nonzero(np.abs(s) >= phi))
        return np.where(s >= phi, 1 << 30, np.where(s <= -phi, -(1 << 30), inside))
    if op in ("wadd", "wsub"):
        sign = 1 if op == "wadd" else -1
        pre_a, pre_b, top = sum_plan(node.value[0], fr[0], fr[1])
        a, b = rshift(args[0], pre_a), rshift(args[1], pre_b)
        return a * (1 << (top - fr[0] + pre_a)) + sign * b * (1 << (top - fr[1] + pre_b))
    if op == "wmulc":
        scale, shift = node.value
        return rshift(args[0] * scale, shift)
    if op in ("div", "sqrt", "vmin", "vmax", "satmul"):
        return _runtime(node, args, fr, events)
    if op == "accadd":
        limit = node.value[0]
        total = args[0] + args[1]
        events.intended["integral bound"] += int(np.count_nonzero(np.abs(total) > limit))
        return np.clip(total, -limit, limit)
    raise ValueError(f"unknown fixed-point operation {op!r}")


def _runtime(node: Node, args: list[IntArray], fr: list[int], events: Events) -> IntArray:
    """The operations of run-time parameters (:mod:`.runtime_ops`), as the C does them."""
    op, k = node.op, node.value[0]  # satmul: the same integer in either C form
    if op == "div":
        num, den = args
        num, den = (num * (1 << k), den) if k >= 0 else (num, den * (1 << -k))
        half = den >> 1  # den > 0: C's den / 2
        return np.where(num >= 0, (num + half) // den, -((-num + half) // den))
    if op == "sqrt":
        radicand = np.maximum(args[0], 0) * (1 << k)
        root = np.array([math.isqrt(int(v)) for v in radicand], dtype=np.int64)
        return np.clip(root, *sqrt_bounds(node.frac, node.lo, node.hi))
    if op in ("vmin", "vmax"):
        a, b = args[0] * (1 << (k - fr[0])), args[1] * (1 << (k - fr[1]))
        active = a > b if op == "vmin" else a < b
        events.intended[f"clamp {op}"] += int(np.count_nonzero(active))
        return rshift(np.minimum(a, b) if op == "vmin" else np.maximum(a, b), k - node.frac)
    product = args[0] * args[1]  # satmul: two int32, exact in int64
    one = 1 << (k + 30)
    events.intended["sat(s/Phi)"] += int(np.count_nonzero(np.abs(product) >= one))
    return np.where(
        product >= one, 1 << 30, np.where(product <= -one, -(1 << 30), rshift(product, k))
    )


def _record(node: Node, value: IntArray, events: Events, valid: npt.NDArray[np.bool_]) -> None:
    if node.wide or node.op in ("angle", "err", "angerr"):
        return
    scale = 2.0**node.frac
    tolerance = 2.0**-16 * node.magnitude * scale + 64.0
    real = value[valid].astype(np.float64)
    outside = (real < node.lo * scale - tolerance) | (real > node.hi * scale + tolerance)
    events.range[f"{node.id} {node.op}"] += int(np.count_nonzero(outside))
    wrapped = np.abs(real) > _INT32 - 1
    events.overflow[f"{node.id} {node.op}"] += int(np.count_nonzero(wrapped))


_PHASES = (0, 1, 2)


def _phase(node: Node) -> int:
    """0: reads of inputs and constants; 1: checked differences; 2: the arithmetic."""
    if node.op in ("input", "angle", "acc", "const"):
        return 1 if node.limit is not None else 0
    return 1 if node.limit is not None else 2


def run(
    program: Program, inputs: Mapping[str, IntArray], *, events: Events | None = None
) -> tuple[IntArray, dict[str, IntArray]]:
    """Execute ``program`` on a batch of integer ``inputs`` (array name -> ``(n, size)``).

    Returns ``(valid, outputs)``: ``valid[i]`` is False where a checked input is
    outside its declared range (the C returns the input status there and writes
    nothing but zero outputs), and ``outputs[name]`` the ``(n, size)`` integers in
    the formats of ``program.outputs``. ``events`` (optional) accumulates the
    counts of :class:`Events` over the valid rows.
    """
    events = events if events is not None else Events()
    data = {k: np.asarray(a, dtype=np.int64) for k, a in inputs.items()}
    n = len(next(iter(data.values())))
    values: list[IntArray] = [np.zeros(n, dtype=np.int64)] * len(program.nodes)
    valid = np.ones(n, dtype=bool)
    angles = [n for n in program.nodes if n.op in ("cos", "sin")]
    sc = None
    if angles:
        array, element = program.nodes[angles[0].args[0]].where  # type: ignore[misc]
        sc = trig.sincos(data[array][:, element], angles[0].value[0])
    for phase in _PHASES:
        for node in program.nodes:
            if _phase(node) != phase:
                continue
            values[node.id] = _evaluate(node, values, program.nodes, data, events, sc)
            if phase == 1 and node.limit is not None:
                raw = values[node.id]
                if node.op == "angerr":
                    raw = wrap32(values[node.args[0]] - values[node.args[1]])
                valid &= np.abs(raw) <= node.limit
            if phase == 2:
                _record(node, values[node.id], events, valid)
        if phase == 1:
            events.rejected += int(np.count_nonzero(~valid))
    outputs = {}
    for name, elements in program.outputs.items():
        columns = []
        for index, frac in elements:
            node = program.nodes[index]
            value = rshift(values[index], node.frac - frac)
            columns.append(np.where(valid, value, 0))
        outputs[name] = np.stack(columns, axis=1)
    return valid, outputs
