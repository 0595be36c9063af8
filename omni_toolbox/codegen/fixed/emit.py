"""C99 text of a :class:`~.law.FixedLaw`: integer-only ``<api>.h`` and ``<api>.c``.

Every value is an ``int32_t`` in its Q format (:mod:`.program`), every product of two
32-bit values rounded exactly (``int64_t`` then a rounding shift; ``fx_mul_S`` forms the same
integer from 16-bit halves on a Cortex-M0, whose 64-bit multiply is a library call), the
integral accumulators ``int64_t``.
No floating type or literal appears in either file. The C relies on what every
C99 compiler for the targets does (and GCC documents): ``>>`` of a negative value
is an arithmetic shift, and converting a ``uint32_t`` above ``INT32_MAX`` to
``int32_t`` wraps modulo 2^32. :mod:`.model` executes the same operations.
"""

from __future__ import annotations

from omni_toolbox.codegen.fixed.helpers import mul_call, sqrt_bounds
from omni_toolbox.codegen.fixed.law import FixedLaw
from omni_toolbox.codegen.fixed.nodes import Node, Program, sum_plan

__all__ = ["live_nodes", "node_table", "program_body"]

_ONE_Q30 = 1 << 30


def _literal(value: int, wide: bool = False) -> str:
    if wide or abs(value) > 2**31 - 1:
        return f"INT64_C({value})"
    return f"({value})" if value < 0 else str(value)


def _round_shift(expr: str, k: int, wide: bool = False) -> str:
    """C of ``(expr + 2^(k-1)) >> k`` (k > 0) or ``expr * 2^-k``."""
    if k == 0:
        return expr
    if k > 0:
        return f"(({expr} + {_literal(1 << (k - 1), wide)}) >> {k})"
    return f"({expr} * {_literal(1 << -k, wide)})"


def _split_product(a: str, k: int, shift: int, sign: int) -> str:
    """C of ``sign round(a k / 2^shift)`` in 32 bits: ``a`` split at ``min(shift, 16)`` bits."""
    split = min(shift, 16)
    high = f"({a} >> {split}) * {_literal(k)}"
    low = f"((uint32_t) {a} & {(1 << split) - 1}u) * {_literal(k)}u"
    inner = f"(int32_t) (({low} + {1 << (shift - 1)}u) >> {split})"
    total = f"({high} + {inner})"
    total = total if shift == split else f"({total} >> {shift - split})"
    return total if sign > 0 else f"-{total}"


def top_of(fracs: list[int], cap: int) -> int:
    """The alignment of an int64 sum (:func:`.nodes.sum_plan`)."""
    return sum_plan(cap, fracs[0], fracs[1])[2]


def _aligned(a: list[str], f: list[int], plan: tuple[int, int, int], sign: str) -> str:
    """C of the two operands rounded by ``pre``, aligned to ``top`` in int64, summed."""
    pre_a, pre_b, top = plan
    terms = []
    for name, frac, pre in ((a[0], f[0], pre_a), (a[1], f[1], pre_b)):
        value = _round_shift(name, pre) if pre else name
        terms.append(f"(int64_t) {value} * {_literal(1 << (top - frac + pre), True)}")
    return f"{terms[0]} {sign} {terms[1]}"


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


def _expression(node: Node, nodes: tuple[Node, ...], name: dict[int, str]) -> str:
    a = [name[i] for i in node.args]
    f = [nodes[i].frac for i in node.args]
    op = node.op
    if op == "view":
        return f"(int32_t) {_round_shift(a[0], node.value[0], True)}"
    if op == "err":
        return f"{a[0]} - {a[1]}"  # after the check of both positions: exact in int32
    if op == "angerr":
        scale, shift, halves = node.value
        if halves:
            return mul_call(shift, halves, f"d{node.id}", _literal(scale))
        product = f"(int64_t) d{node.id} * {_literal(scale)}"
        return f"(int32_t) {_round_shift(product, shift, True)}"
    if op in ("cos", "sin"):
        return f"fx_{op}"
    if op == "mul" and node.value:
        return mul_call(node.value[0], node.value[1], a[0], a[1])
    if op == "mul":
        return (
            f"(int32_t) {_round_shift(f'(int64_t) {a[0]} * {a[1]}', f[0] + f[1] - node.frac, True)}"
        )
    if op == "mulk":
        k, ra, shift = node.value
        return _round_shift(f"({_round_shift(a[0], ra)} * {_literal(k)})", shift)
    if op == "mulks":
        return _split_product(a[0], *node.value)
    if op == "mulsr":
        shift, cut = (*node.value, 15)[:2]
        trig = _round_shift(a[0], cut)
        high = f"({a[1]} >> 16) * {trig}"
        low = f"(int32_t) ((uint32_t) {a[1]} & 0xFFFFu) * {trig}"
        if shift >= 16:
            return _round_shift(f"({high} + (({low} + 32768) >> 16))", shift - 16)
        return f"{high} * {1 << (16 - shift)} + (({low} + {1 << (shift - 1)}) >> {shift})"
    if op == "mul16":
        ra, rb, shift = node.value
        return _round_shift(f"({_round_shift(a[0], ra)} * {_round_shift(a[1], rb)})", shift)
    if op in ("add", "sub"):
        sign = "+" if op == "add" else "-"
        ka, kb = f[0] - node.frac, f[1] - node.frac
        if 0 <= ka <= 30 and 0 <= kb <= 30:
            return f"{_round_shift(a[0], ka)} {sign} {_round_shift(a[1], kb)}"
        total = _aligned(a, f, sum_plan(node.frac + 30, f[0], f[1]), sign)
        return (
            f"(int32_t) {_round_shift(f'({total})', top_of(f, node.frac + 30) - node.frac, True)}"
        )
    if op == "neg":
        return f"-{a[0]}"
    if op == "twice":
        return a[0]
    if op == "scale":
        return a[0] if node.value[0] > 0 else f"-{a[0]}"
    if op in ("fmin", "fmax"):
        c = _literal(node.value[0])
        compare = "<" if op == "fmin" else ">"
        return f"{a[0]} {compare} {c} ? {a[0]} : {c}"
    if op == "satdiv" and len(node.value) == 4:
        phi, k, shift, _ = node.value
        inside = _split_product(a[0], k, shift, 1)
        return f"{a[0]} >= {phi} ? {_ONE_Q30} : ({a[0]} <= -{phi} ? -{_ONE_Q30} : {inside})"
    if op == "satdiv":
        phi, shift = node.value
        inside = _round_shift(f"(int64_t) {a[0]} * {a[1]}", shift, True)
        return (
            f"{a[0]} >= {phi} ? {_ONE_Q30} : ({a[0]} <= -{phi} ? -{_ONE_Q30} : (int32_t) {inside})"
        )
    if op in ("wadd", "wsub"):
        sign = "+" if op == "wadd" else "-"
        return _aligned(a, f, sum_plan(node.value[0], f[0], f[1]), sign)
    if op == "wmulc":
        scale, shift = node.value
        return _round_shift(f"{a[0]} * {_literal(scale, True)}", shift, True)
    if op in ("div", "sqrt", "vmin", "vmax", "satmul"):
        return _runtime_expression(node, a, f)
    if op == "accadd":
        return f"{a[0]} + {a[1]}"
    raise ValueError(f"unknown fixed-point operation {op!r}")


def _picks_first(op: str, a: list[str], f: list[int]) -> str:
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


def _converted(name: str, frac: int, to: int) -> str:
    """C of ``name`` (Q ``frac``) in Q ``to`` rounded as :func:`.model.rshift` (int32)."""
    return _round_shift(name, frac - to)


def _widened(name: str, k: int) -> str:
    """C of ``name * 2^k`` in int64 (``k >= 0``)."""
    return f"(int64_t) {name}" if k == 0 else f"((int64_t) {name} * {_literal(1 << k, True)})"


def _runtime_expression(node: Node, a: list[str], f: list[int]) -> str:
    """C of the operations of run-time parameters (:mod:`.runtime_ops`)."""
    op, k = node.op, node.value[0]
    if op == "div":
        num, den = (
            (_widened(a[0], k), f"(int64_t) {a[1]}")
            if k >= 0
            else (
                f"(int64_t) {a[0]}",
                _widened(a[1], -k),
            )
        )
        return f"fx_div({num}, {den})"
    if op == "sqrt":
        lo, hi = sqrt_bounds(node.frac, node.lo, node.hi)
        radicand = f"(uint64_t) ({a[0]} > 0 ? {a[0]} : 0) * UINT64_C({1 << k})"
        return f"fx_isqrt({radicand}, {lo}, {hi})"
    if op in ("vmin", "vmax"):
        x, y = (_converted(a[i], f[i], node.frac) for i in (0, 1))
        return f"({_picks_first(op, a, f)} ? {x} : {y})"
    product = f"((int64_t) {a[0]} * {a[1]})"
    one = _literal(1 << (k + 30), True)
    inside = f"(int32_t) {_round_shift(product, k, True)}"
    return f"{product} >= {one} ? {_ONE_Q30} : ({product} <= -{one} ? -{_ONE_Q30} : {inside})"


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
    lines: list[str] = []
    for node in nodes:
        if node.id not in live:
            continue
        if node.op == "const":
            name[node.id] = _literal(node.value[0])
        elif node.op in ("input", "angle", "acc"):
            array, element = node.where  # type: ignore[misc]
            ctype = "int64_t" if node.wide else "int32_t"
            lines.append(
                f"  const {ctype} n{node.id} = {source[array].format(element)};"
                f"  /* {array}[{element}]: {_format(node)} */"
            )
    # Every input first, then the errors: ``||`` evaluates in order, so a position error
    # is only formed (``ref - pose``, exact in int32) of two positions already accepted.
    checks: list[str] = []
    derived: list[str] = []
    errors: list[str] = []
    for node in program.checked():
        if node.id not in live and node.op == "input":
            continue
        value = f"n{node.id}"
        if node.op == "err":
            value = f"({_expression(node, nodes, name)})"
            errors.append(
                f"  const int32_t n{node.id} = {_expression(node, nodes, name)};"
                f"  /* error, {_format(node)} */"
            )
        elif node.op == "angerr":
            a, b = (name[i] for i in node.args)
            # The difference modulo 2^32 as a signed value, without relying on the
            # implementation-defined conversion of a uint32_t above INT32_MAX (so that a
            # static analysis checking every signed conversion proves it): GCC makes it
            # the one subtraction the plain conversion is.
            lines.append(
                f"  const uint32_t w{node.id} = (uint32_t) {a} - (uint32_t) {b};"
                "  /* wrapped heading error, binary angle */"
            )
            lines.append(
                f"  const int32_t d{node.id} = w{node.id} < 0x80000000u ? (int32_t) w{node.id}"
                f" : -(int32_t) ~w{node.id} - 1;"
            )
            value = f"d{node.id}"
        test = f"{value} > {node.limit} || {value} < -{node.limit}"
        (checks if node.op == "input" else derived).append(test)
    if checks or derived:
        condition = "\n      || ".join(checks + derived)
        lines.append(f"  if ({condition}) {{")
        lines += [f"    {z}" for z in zero]
        lines.append(f"    return {status_input};")
        lines.append("  }")
    lines += errors
    if any(n.op in ("cos", "sin") and n.id in live for n in nodes):
        angle = next(n for n in nodes if n.op in ("cos", "sin"))
        lines.append("  int32_t fx_cos, fx_sin;")
        lines.append(f"  fx_sincos({name[angle.args[0]]}, &fx_cos, &fx_sin);")
    for node in nodes:
        if node.id not in live or node.op in ("const", "input", "angle", "acc", "err"):
            continue
        if node.op in ("cos", "sin"):
            name[node.id] = f"fx_{node.op}"
            continue
        if node.op == "twice":
            name[node.id] = name[node.args[0]]
            continue
        if node.op == "satmul" and len(node.value) == 4:
            # |s| >= S0: outside the layer for every q; inside, s q in 32 bits (runtime_ops).
            k, outside, m, variant = node.value
            s, q = (name[i] for i in node.args)
            product = mul_call(k + m, variant, _round_shift(s, -m), q)
            lines.append(
                f"  int32_t n{node.id} = {s} >= {outside} ? {_ONE_Q30} : ({s} <= -{outside}"
                f" ? -{_ONE_Q30} : {product});  /* {_format(node)} */"
            )
            lines.append(
                f"  if (n{node.id} > {_ONE_Q30}) n{node.id} = {_ONE_Q30};"
                f" else if (n{node.id} < -{_ONE_Q30}) n{node.id} = -{_ONE_Q30};"
            )
            continue
        expression = _expression(node, nodes, name)
        if node.op == "accadd":
            limit = _literal(node.value[0], True)
            lines.append(f"  int64_t n{node.id} = {expression};  /* {_format(node)} */")
            lines.append(
                f"  if (n{node.id} > {limit}) n{node.id} = {limit};"
                f" else if (n{node.id} < -{limit}) n{node.id} = -{limit};"
            )
            continue
        ctype = "int64_t" if node.wide else "int32_t"
        lines.append(f"  const {ctype} n{node.id} = {expression};  /* {_format(node)} */")
    for line in store:
        lines.append(line)
    body = "\n".join(lines) + "\n"
    for output in outputs:
        for j, (index, frac) in enumerate(program.outputs[output]):
            node = nodes[index]
            if node.wide and node.frac != frac:
                value = f"(int32_t) {_round_shift(name[index], node.frac - frac, True)}"
            else:
                value = _round_shift(name[index], node.frac - frac)
            body = body.replace(f"{{{output}{j}}}", value)
    return body


def node_table(law: FixedLaw) -> list[str]:
    """Comment lines: the format and range of every live node of the step."""
    live = live_nodes(law.step, ("voltage", "s", "x_next"))
    return [
        f"  n{n.id:<4} {n.op:<7} {_format(n)}"
        for n in law.step.nodes
        if n.id in live and n.op != "const"
    ]
