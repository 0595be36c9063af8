"""Rewrites of a CasADi SX function, instruction by instruction, before it is printed to C.

Each rewrite replays the SX algorithm (``Function.instruction_*``) with
``SX.unary``/``SX.binary`` and changes one kind of instruction; everything
else is rebuilt as it was, so the result computes the same function up to
rounding (each rewrite states its effect):

* :func:`reciprocal_divisions`: ``x / c`` with ``c`` a nonzero constant becomes
  ``x * (1/c)``;
* :func:`shared_subexpression`: one given expression of input elements (the
  heading wrap) becomes a new input, which the caller computes with a fast path;
* :func:`shared_trig`: ``cos`` and ``sin`` of one input element become a new
  input ``trig = [cos, sin]``, so the caller computes both with one argument
  reduction (:mod:`omni_toolbox.codegen.trig`);
* :func:`hoist_parameter_divisions`: every division by an expression of the
  parameter input ``p`` alone becomes a multiplication by a new input ``q``,
  with ``q = 1/denominator(p)`` computed by a second function ``setup(p) -> q``
  (run once when the parameters are set, not at every step);
* :func:`with_check_sum` adds an output, the sum of chosen inputs and outputs,
  which is finite unless one of them is not (or the sum overflows): the C
  wrapper's fail-safe tests it, computed where the values are already in registers.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import casadi

__all__ = [
    "hoist_parameter_divisions",
    "passed_through",
    "reciprocal_divisions",
    "shared_subexpression",
    "shared_trig",
    "strict_inputs",
    "with_check_sum",
]

# rule(op, operand slots, default) -> the instruction's result, or None for the default.
Rule = Callable[[int, list[int], Callable[[], "casadi.SX"]], "casadi.SX | None"]


def _replay(
    function: casadi.Function,
    inputs: list[casadi.SX],
    rule: Rule,
    work: dict[int, casadi.SX],
    stored: Callable[[int], None] | None = None,
) -> list[casadi.SX]:
    """The outputs of ``function`` rebuilt on ``inputs``; ``rule`` may replace instructions.

    ``work`` maps CasADi's work slots to their current SX value; ``rule`` reads
    it. Work slots are reused, so a result is stored only after its operands
    are read; ``stored(slot)`` is called after each store.
    """
    import casadi as ca

    outputs = [ca.SX.zeros(function.sparsity_out(i)) for i in range(function.n_out())]
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        args = list(function.instruction_input(k))
        out = function.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outputs[out[0]][out[1]] = work[args[0]]
            continue

        def default(op: int = op, args: list[int] = args, k: int = k) -> casadi.SX:
            if op == ca.OP_CONST:
                return ca.SX(float(function.instruction_constant(k)))
            if op == ca.OP_INPUT:
                return inputs[args[0]][args[1]]
            if len(args) == 1:
                return ca.SX.unary(op, work[args[0]])
            return ca.SX.binary(op, work[args[0]], work[args[1]])

        replaced = rule(op, args, default)
        work[out[0]] = default() if replaced is None else replaced
        if stored is not None:
            stored(out[0])
    return outputs


def _rebuilt(
    function: casadi.Function,
    inputs: list[casadi.SX],
    outputs: list[casadi.SX],
    names_in: list[str],
) -> casadi.Function:
    import casadi as ca

    return ca.Function(function.name(), inputs, outputs, names_in, function.name_out())


def reciprocal_divisions(function: casadi.Function) -> casadi.Function:
    """``function`` with each ``x / c`` (``c`` a nonzero constant) rebuilt as ``x * (1/c)``.

    Constant folding leaves ``x / M``, ``s / Phi``, ``x / K_aw`` as divisions,
    and ``-O2`` may not rewrite them itself (it is not exact): the results
    differ by rounding only (at most an ulp or so per operation).
    """
    import casadi as ca

    inputs = function.sx_in()
    work: dict[int, casadi.SX] = {}

    def rule(op: int, args: list[int], default: Callable[[], casadi.SX]) -> casadi.SX | None:
        if op == ca.OP_DIV:
            divisor = work[args[1]]
            if divisor.is_constant() and float(divisor) != 0.0:
                return work[args[0]] * (1.0 / float(divisor))
        return None

    outputs = _replay(function, inputs, rule, work)
    return _rebuilt(function, inputs, outputs, function.name_in())


def shared_trig(function: casadi.Function, *, source: str, element: int) -> casadi.Function:
    """``function`` with ``cos``/``sin`` of input ``source[element]`` read from a new last input.

    The new input is ``trig = [cos(a), sin(a)]`` with ``a = source[element]``;
    a ``cos`` or ``sin`` of anything else is left alone. The caller must pass
    the values, computed however it likes (here with one argument reduction).
    """
    import casadi as ca

    inputs = [*function.sx_in(), ca.SX.sym("trig", 2)]
    angle = inputs[function.name_in().index(source)][element]
    trig = inputs[-1]
    work: dict[int, casadi.SX] = {}

    def rule(op: int, args: list[int], default: Callable[[], casadi.SX]) -> casadi.SX | None:
        if op in (ca.OP_COS, ca.OP_SIN) and ca.is_equal(work[args[0]], angle):
            return trig[0] if op == ca.OP_COS else trig[1]
        return None

    outputs = _replay(function, inputs, rule, work)
    return _rebuilt(function, inputs, outputs, [*function.name_in(), "trig"])


def shared_subexpression(
    function: casadi.Function,
    pattern: casadi.Function,
    *,
    operands: tuple[tuple[str, int], ...],
    name: str,
) -> tuple[casadi.Function, bool]:
    """``function`` with every occurrence of ``pattern(operands)`` read from a new last input.

    ``pattern`` is a scalar SX function of ``len(operands)`` scalars; each
    operand is an input element ``(input name, element)`` of ``function``. An
    instruction whose value is structurally that expression (``casadi.is_equal``)
    becomes the new input ``name``, which the caller computes (e.g. with a fast
    path the SX cannot express). Returns the function and whether the
    expression was found (unchanged function, and False, if not).
    """
    import casadi as ca

    inputs = function.sx_in()
    target = pattern.call([inputs[function.name_in().index(n)][k] for n, k in operands])[0]
    new = ca.SX.sym(name)
    work: dict[int, casadi.SX] = {}
    found: list[bool] = []

    def rule(op: int, args: list[int], default: Callable[[], casadi.SX]) -> casadi.SX | None:
        if op in (ca.OP_CONST, ca.OP_INPUT):
            return None
        value = default()
        if ca.is_equal(value, target, 64):
            found.append(True)
            return new
        return value

    outputs = _replay(function, [*inputs, new], rule, work)
    if not found:
        return function, False
    return _rebuilt(function, [*inputs, new], outputs, [*function.name_in(), name]), True


def hoist_parameter_divisions(
    function: casadi.Function, *, parameter: str, name: str
) -> tuple[casadi.Function, casadi.Function]:
    """Move the divisions by parameter expressions out of ``function`` into ``setup(p) -> q``.

    Parameters
    ----------
    function : casadi.Function
        An SX function with an input called ``parameter`` (``p``).
    parameter : str
        The name of that input.
    name : str
        Name of the returned setup function.

    Returns
    -------
    law : casadi.Function
        ``function`` with one more (last) input ``q``: each ``x / d(p)`` is now
        ``x * q_j``, so the law divides by nothing that depends on ``p`` alone.
    setup : casadi.Function
        ``(p) -> q`` with ``q_j = 1 / d_j(p)``, in the order the divisions occur;
        equal denominators share one ``q_j``.
    """
    import casadi as ca

    inputs = function.sx_in()
    p_index = function.name_in().index(parameter)
    work: dict[int, casadi.SX] = {}
    pure: dict[int, casadi.SX] = {}  # work slot -> its value in terms of p alone
    reciprocals: list[casadi.SX] = []
    q_symbols: list[casadi.SX] = []

    def reciprocal(denominator: casadi.SX) -> int:
        inverse = 1.0 / denominator
        for j, known in enumerate(reciprocals):
            if ca.is_equal(known, inverse, 3):
                return j
        reciprocals.append(inverse)
        q_symbols.append(ca.SX.sym(f"q_{len(q_symbols)}"))
        return len(reciprocals) - 1

    pending: list[casadi.SX] = []  # the p-only value of the current instruction, if any

    def pure_value(op: int, args: list[int]) -> casadi.SX:
        if len(args) == 1:
            return ca.SX.unary(op, pure[args[0]])
        return ca.SX.binary(op, pure[args[0]], pure[args[1]])

    def rule(op: int, args: list[int], default: Callable[[], casadi.SX]) -> casadi.SX | None:
        pending.clear()
        if op == ca.OP_CONST or (op == ca.OP_INPUT and args[0] == p_index):
            pending.append(default())
            return None
        divisor = work[args[1]] if op == ca.OP_DIV else None
        if divisor is not None and divisor.is_constant() and float(divisor) != 0.0:
            scale = 1.0 / float(divisor)
            if args[0] in pure:
                pending.append(pure[args[0]] * scale)
            return work[args[0]] * scale
        if op == ca.OP_INV and args[0] in pure:
            j = reciprocal(pure[args[0]])
            pending.append(reciprocals[j])
            return q_symbols[j]
        if op == ca.OP_DIV and args[1] in pure:
            j = reciprocal(pure[args[1]])
            if args[0] in pure:
                pending.append(pure[args[0]] * reciprocals[j])
            return work[args[0]] * q_symbols[j]
        if op != ca.OP_INPUT and all(a in pure for a in args):
            pending.append(pure_value(op, args))
        return None

    def stored(slot: int) -> None:
        if pending:
            pure[slot] = pending[0]
        else:
            pure.pop(slot, None)

    outputs = _replay(function, inputs, rule, work, stored)
    q = ca.SX.sym("q", len(q_symbols))
    if q_symbols:
        # One substitution for all outputs keeps the subexpressions they share shared.
        outputs = ca.substitute(outputs, [ca.vertcat(*q_symbols)], [q])
    law = ca.Function(
        function.name(), [*inputs, q], outputs, [*function.name_in(), "q"], function.name_out()
    )
    setup_out = ca.vertcat(*reciprocals) if reciprocals else ca.SX(0, 1)
    setup = ca.Function(name, [inputs[p_index]], [setup_out], [parameter], ["q"])
    return law, setup


def _balanced(terms: list[casadi.SX]) -> casadi.SX:
    while len(terms) > 1:
        pairs = [terms[i] + terms[i + 1] for i in range(0, len(terms) - 1, 2)]
        terms = pairs + ([terms[-1]] if len(terms) % 2 else [])
    return terms[0]


def _strict_ops() -> frozenset[int]:
    """Opcodes whose result is NaN or +-Inf whenever an operand is (see :func:`strict_inputs`)."""
    import casadi as ca

    names = ("OP_ADD", "OP_SUB", "OP_MUL", "OP_NEG", "OP_TWICE", "OP_SQ", "OP_SQRT", "OP_FABS")
    return frozenset(getattr(ca, n) for n in names if hasattr(ca, n)) | {ca.OP_SIN, ca.OP_COS}


def strict_inputs(function: casadi.Function, outputs: tuple[str, ...]) -> set[tuple[int, int]]:
    """The input elements ``(input, element)`` whose non-finiteness must reach ``outputs``.

    A NaN or ``+-Inf`` operand of ``+``, ``-``, ``*``, ``sqrt``, ``|.|``, ``sin``
    or ``cos`` (and the numerator of ``/``) makes the result NaN or ``+-Inf``
    (``Inf - Inf`` and ``Inf * 0`` are NaN). Every other operation may absorb
    it (``min(Inf, c) = c``, ``x / Inf = 0``, ``exp(-Inf) = 0``) and is not
    followed. An element returned here makes some element of ``outputs``
    non-finite whenever it is non-finite itself, whatever the other inputs.
    """
    import casadi as ca

    strict = _strict_ops()
    reach: dict[int, frozenset[tuple[int, int]]] = {}
    found: set[tuple[int, int]] = set()
    wanted = {function.name_out().index(n) for n in outputs}
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        args = list(function.instruction_input(k))
        out = function.instruction_output(k)
        if op == ca.OP_OUTPUT:
            if out[0] in wanted:
                found |= reach.get(args[0], frozenset())
            continue
        if op == ca.OP_INPUT:
            value = frozenset({(args[0], args[1])})
        elif op in strict:
            value = frozenset().union(*(reach.get(a, frozenset()) for a in args))
        elif op == ca.OP_DIV:
            value = reach.get(args[0], frozenset())
        else:
            value = frozenset()
        reach[out[0]] = value
    return found


def passed_through(function: casadi.Function, output: str, source: str) -> tuple[int, ...]:
    """The elements ``k`` of ``output`` that are exactly element ``k`` of input ``source``."""
    import casadi as ca

    symbols = function.sx_in()
    value = function.call(symbols)[function.name_out().index(output)]
    given = symbols[function.name_in().index(source)]
    n = min(function.size1_out(output), function.size1_in(source))
    return tuple(k for k in range(n) if ca.is_equal(value[k], given[k]))


def with_check_sum(
    function: casadi.Function,
    *,
    inputs: tuple[str, ...],
    outputs: tuple[str, ...],
    trusted: tuple[str, ...] = (),
    derived: dict[str, tuple[tuple[str, int], ...]] | None = None,
) -> casadi.Function:
    """``function`` with one more (last) output ``check``: finite iff the values are.

    ``check`` is the sum, as a balanced tree of additions, of every element of
    ``outputs`` and of those elements of ``inputs`` whose non-finiteness does
    not necessarily reach ``outputs`` (:func:`strict_inputs`). Output elements
    that are an input element of ``trusted`` unchanged (an input the caller
    knows to be finite, e.g. the stored state) are left out. ``derived`` names
    inputs the caller computes from input elements, non-finite whenever one of
    those is (the wrapped heading error, cos and sin of the heading): when such
    an input reaches ``outputs``, so do the elements it is computed from. ``check`` is NaN
    or ``+-Inf`` whenever one of the named inputs or outputs is (and when the
    sum overflows), and finite otherwise.
    """
    import casadi as ca

    symbols = function.sx_in()
    results = function.call(symbols)
    covered = strict_inputs(function, outputs)
    for name, sources in (derived or {}).items():
        index = function.name_in().index(name)
        if any(i == index for i, _ in covered):
            covered |= {(function.name_in().index(n), k) for n, k in sources}
    terms = [
        symbols[i][k]
        for i in (function.name_in().index(n) for n in inputs)
        for k in range(function.size1_in(i))
        if (i, k) not in covered
    ]
    known = [symbols[function.name_in().index(n)] for n in trusted]
    for name in outputs:
        value = results[function.name_out().index(name)]
        for k in range(value.numel()):
            element = value[k]
            if not any(ca.is_equal(element, s[j]) for s in known for j in range(s.numel())):
                terms.append(element)
    return ca.Function(
        function.name(),
        symbols,
        [*results, _balanced(terms)],
        function.name_in(),
        [*function.name_out(), "check"],
    )
