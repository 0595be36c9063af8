"""The operations of the table that no default or sweep export lowers: their C = their model.

The exports' tests compile every operation an export uses and compare it with the model bit
for bit; four forms of :data:`omni_toolbox.codegen.fixed.lowering.ops.OPERATIONS` occur in none of
the four default exports and in no sweep case with the design gains (both lowerings each;
counted on 2026-12-24): ``mul16`` (two 16-bit halves of the fast lowering), ``wsub`` (an
exact int64 difference), ``mul`` in int64 (no ``fx_mul``) and ``satmul`` without the
pre-compared form. Each is lowered here as a one-node program, its C written by
:func:`~omni_toolbox.codegen.fixed.c_text.emit.program_body`, compiled and run on random integers
of its range against :func:`~omni_toolbox.codegen.fixed.lowering.model.run`, and the model against
its exact value (:func:`~omni_toolbox.codegen.fixed.lowering.model.exact`) within the rounding of
its shifts.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox.codegen.build import compile_shared
from omni_toolbox.codegen.fixed.c_text.emit import program_body
from omni_toolbox.codegen.fixed.lowering import model
from omni_toolbox.codegen.fixed.lowering.nodes import Node, Program
from omni_toolbox.codegen.fixed.lowering.ops import OPERATIONS

_DRIVER = """#include <stdint.h>

static void one(const int32_t *v, int64_t *y) {{
{body}}}

void run(int n, const int32_t *v, int64_t *y) {{
  for (int i = 0; i < n; ++i) one(v + 2 * i, y + i);
}}
"""


def _inputs(f0: int, f1: int, lo1: float = -1.0) -> list[Node]:
    return [
        Node(0, "input", (), f0, -1.0, 1.0, where=("v", 0)),
        Node(1, "input", (), f1, lo1, 1.0, where=("v", 1)),
    ]


# name -> (the two inputs, the node of the operation, output frac, bound of |model - exact|)
CASES = {
    "mul16": (_inputs(28, 28), Node(2, "mul16", (0, 1), 20, -1.0, 1.0, value=(13, 13, 10)), 20, 33),
    "wsub": (
        _inputs(28, 20),
        Node(2, "wsub", (0, 1), 28, -2.0, 2.0, wide=True, value=(40,)),
        28,
        0,
    ),
    "mul int64": (_inputs(28, 28), Node(2, "mul", (0, 1), 26, -1.0, 1.0), 26, 0.5),
    "satmul": (
        [Node(0, "input", (), 24, -4.0, 4.0, where=("v", 0)), *_inputs(20, 20, 0.25)[1:]],
        Node(2, "satmul", (0, 1), 30, -1.0, 1.0, value=(14,)),
        30,
        0.5,
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_operation_c_equals_model(name: str, tmp_path: Path) -> None:
    inputs, node, frac, bound = CASES[name]
    assert node.op in OPERATIONS
    program = Program(name=name, nodes=(*inputs, node), outputs={"y": ((2, frac),)})
    body = program_body(
        program,
        outputs=("y",),
        source={"v": "v[{}]"},
        status_input="1",
        zero=[],
        store=["  y[0] = {y0};"],
    )
    source = tmp_path / "op.c"
    source.write_text(_DRIVER.format(body=body))
    library = compile_shared([source], tmp_path / "libop.so")
    rng = np.random.default_rng(11)
    n = 20_000
    columns = []
    for item in inputs:
        lo, hi = (round(b * 2.0**item.frac) for b in (item.lo, item.hi))
        columns.append(rng.integers(lo, hi + 1, n))
    v = np.ascontiguousarray(np.stack(columns, axis=1), dtype=np.int32)
    y = np.zeros(n, dtype=np.int64)
    pointer = ctypes.c_void_p
    library.run(ctypes.c_int(n), pointer(v.ctypes.data), pointer(y.ctypes.data))
    _, got = model.run(program, {"v": v.astype(np.int64)})
    assert np.array_equal(got["y"][:, 0], y)
    assert len(np.unique(y)) > 1000  # the inputs drive the operation, not one saturated end
    exact = model.exact(program, {"v": v.astype(np.int64)})["y"][:, 0]
    assert np.max(np.abs(got["y"][:, 0] - exact)) <= bound
