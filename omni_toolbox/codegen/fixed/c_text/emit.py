"""C99 text of a :class:`~.law.FixedLaw`: integer-only ``<api>.h`` and ``<api>.c``.

Every value is an ``int32_t`` in its Q format (:mod:`.program`), every product of two
32-bit values rounded exactly (``int64_t`` then a rounding shift; ``fx_mul_S`` forms the same
integer from 16-bit halves on a Cortex-M0, whose 64-bit multiply is a library call), the
integral accumulators ``int64_t``. The C of each node is the ``c`` text of its operation in
:data:`.ops.OPERATIONS`, beside the ``model`` that :mod:`.model` executes.
No floating type or literal appears in either file. The C relies on what every
C99 compiler for the targets does (and GCC documents): ``>>`` of a negative value
is an arithmetic shift, and (in an ``fx_mul_S`` from halves with a two-word middle term, and
the header's ``TO_ANGLE``) converting a ``uint32_t`` above ``INT32_MAX`` to ``int32_t`` wraps
modulo 2^32; the heading error wraps without that conversion (:class:`.ops.AngErr`).
"""

from __future__ import annotations

from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
from omni_toolbox.codegen.fixed.lowering.nodes import Node, Program
from omni_toolbox.codegen.fixed.lowering.ops import Trig, operation, output_c

__all__ = ["live_nodes", "node_table", "program_body"]


def live_nodes(program: Program, outputs: tuple[str, ...]) -> set[int]:
    """Ids of the nodes the named outputs depend on."""
    live: set[int] = set()
    stack = [index for name in outputs for index, _ in program.outputs[name]]
    while stack:
        index = stack.pop()
        if index in live:
            continue
        live.add(index)
        stack.extend(program.node(index).args)
    return live


def _format(node: Node) -> str:
    kind = "int64" if node.wide else "int32"
    if node.op == "angle":
        return "binary angle (2^32 = one turn)"
    return f"{kind} Q{node.frac} [{node.lo:.4g}, {node.hi:.4g}]"


def program_body(
    program: Program,
    *,
    outputs: tuple[str, ...],
    source: dict[str, str],
    status_input: str,
    zero: list[str],
    store: list[str],
) -> str:
    """The statements of one function: reads, checks, arithmetic, writes.

    ``source`` maps input arrays to C expressions (``x`` elements are state fields);
    ``zero`` are the statements of a rejected call, ``store`` those that write
    output ``name[j]`` from ``{name}{j}`` placeholders, formatted here.
    """
    live = live_nodes(program, outputs)
    nodes = program.nodes
    name = {n.id: f"n{n.id}" for n in nodes}

    def c_of(node: Node) -> tuple[list[str], list[int]]:
        return [name[i] for i in node.args], [nodes[i].frac for i in node.args]

    lines: list[str] = []
    for node in nodes:
        entry = operation(node.op)
        if node.id not in live or entry.stage != "read":
            continue
        if entry.alias:
            name[node.id] = entry.c(node, [], [])
        else:
            array, element = node.where  # type: ignore[misc]
            lines += entry.statements(node, [source[array].format(element)], [], _format(node))
    # Every input first, then the errors: ``||`` evaluates in order, so a position error
    # is only formed (``ref - pose``, exact in int32) of two positions already accepted.
    checks: list[str] = []
    derived: list[str] = []
    for node in program.checked():
        if node.id not in live and node.op == "input":
            continue
        before, value = operation(node.op).check(node, *c_of(node), _format(node))
        lines += before
        test = f"{value} > {node.limit} || {value} < -{node.limit}"
        (checks if node.op == "input" else derived).append(test)
    if checks or derived:
        condition = "\n      || ".join(checks + derived)
        lines.append(f"  if ({condition}) {{")
        lines += [f"    {z}" for z in zero]
        lines.append(f"    return {status_input};")
        lines.append("  }")
    for node in program.checked():
        entry = operation(node.op)
        if entry.stage == "check":
            lines += entry.statements(node, *c_of(node), _format(node))
    lines += Trig.sincos_c(nodes, name, live)
    for node in nodes:
        entry = operation(node.op)
        if node.id not in live or entry.stage != "arithmetic":
            continue
        if entry.alias:
            name[node.id] = entry.c(node, *c_of(node))
        else:
            lines += entry.statements(node, *c_of(node), _format(node))
    for line in store:
        lines.append(line)
    body = "\n".join(lines) + "\n"
    for output in outputs:
        for j, (index, frac) in enumerate(program.outputs[output]):
            body = body.replace(f"{{{output}{j}}}", output_c(name[index], nodes[index], frac))
    return body


def node_table(law: FixedLaw) -> list[str]:
    """Comment lines: the format and range of every live node of the step."""
    live = live_nodes(law.step, ("voltage", "s", "x_next"))
    return [
        f"  n{n.id:<4} {n.op:<7} {_format(n)}"
        for n in law.step.nodes
        if n.id in live and n.op != "const"
    ]
