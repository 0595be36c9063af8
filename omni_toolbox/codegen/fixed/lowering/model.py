"""The bit-accurate model of the generated fixed-point program, in NumPy ``int64``.

:func:`run` executes a :class:`~.program.Program` on a batch: every node by the
``model`` of its operation in :data:`.ops.OPERATIONS`, the integers the C text of the
same entry (:mod:`.emit`) computes: the same rounding shifts, the same two's-complement
wraps. The C and this model agree bit for bit (a test compiles the C and compares 10,000
inputs). Each run also counts **events**: a node outside its analysed range or outside
``int32`` (there should be none), and the intended saturations (``sat(s/Phi)`` at +-1,
the voltage clamp, the accumulator bound) and input rejections.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.fixed.lowering.nodes import Node, Program
from omni_toolbox.codegen.fixed.lowering.ops import (
    Run,
    Trig,
    operation,
    output_model,
    rshift,
    split_product,
    wrap32,
)

__all__ = ["Events", "exact", "rshift", "run", "split_product", "wrap32"]

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]

_INT32 = 2**31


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


def _record(node: Node, value: IntArray, events: Events, valid: npt.NDArray[np.bool_]) -> None:
    if node.wide or not operation(node.op).recorded:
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
    """0: reads of inputs and constants; 1: checked values; 2: the arithmetic."""
    if node.limit is not None:
        return 1
    return 0 if operation(node.op).stage == "read" else 2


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
    context = Run(data, Trig.sincos(program.nodes, data), events.intended)
    for phase in _PHASES:
        for node in program.nodes:
            if _phase(node) != phase:
                continue
            entry = operation(node.op)
            operands = [values[a] for a in node.args]
            fracs = [program.nodes[a].frac for a in node.args]
            values[node.id] = entry.model(node, operands, fracs, context)
            if phase == 1:
                raw = entry.checked(node, values[node.id], operands)
                valid &= np.abs(raw) <= node.limit
            if phase == 2:
                _record(node, values[node.id], events, valid)
        if phase == 1:
            events.rejected += int(np.count_nonzero(~valid))
    outputs = {}
    for name, elements in program.outputs.items():
        columns = []
        for index, frac in elements:
            value = output_model(values[index], program.nodes[index], frac)
            columns.append(np.where(valid, value, 0))
        outputs[name] = np.stack(columns, axis=1)
    return valid, outputs


def exact(program: Program, inputs: Mapping[str, IntArray]) -> dict[str, FloatArray]:
    """``program`` on integer ``inputs`` in real arithmetic: every node by the ``exact`` of its
    operation (:data:`.ops.OPERATIONS`), the same saturations and clamps but no rounding.

    Returns ``outputs[name]``, ``(n, size)`` floats in the formats of ``program.outputs``
    (:func:`run`'s integers less their rounding errors; sin/cos are the table's, whose error
    is :mod:`.trig`'s). Rows a check refuses are computed as any other.
    """
    data = {k: np.asarray(a, dtype=np.int64) for k, a in inputs.items()}
    context = Run(data, Trig.sincos(program.nodes, data))
    values: list[FloatArray] = []
    for node in program.nodes:
        operands = [values[a] for a in node.args]
        fracs = [program.nodes[a].frac for a in node.args]
        values.append(operation(node.op).exact(node, operands, fracs, context))
    return {
        name: np.stack(
            [values[i] * 2.0 ** (frac - program.nodes[i].frac) for i, frac in elements], axis=1
        )
        for name, elements in program.outputs.items()
    }
