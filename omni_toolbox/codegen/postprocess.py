"""Text transforms that make CasADi's C firmware-clean (see :mod:`omni_toolbox.codegen.generate`).

Each function takes and returns C source text; none changes what the code
computes except :func:`single_precision` (the arithmetic type) and
:func:`ternary_min_max` (identical for non-NaN operands).
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from omni_toolbox.exceptions import GeneratedCodeError

__all__ = [
    "direct_pointers",
    "drop_null_checks",
    "fast_ceil",
    "float_literal",
    "function_bodies",
    "single_precision",
    "static_helpers",
    "ternary_min_max",
    "void_unused_parameters",
    "work_sizes",
]

# C99 <math.h> functions CasADi may print; in float mode each becomes its f form.
_MATH = (
    "sin",
    "cos",
    "tan",
    "sqrt",
    "fabs",
    "fmax",
    "fmin",
    "exp",
    "log",
    "tanh",
    "pow",
    "atan2",
    "ceil",
    "floor",
)
_MATH_CALL = re.compile(r"(?<![\w.])(" + "|".join(_MATH) + r")\(")
_FLOAT_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
_FUNCTION = re.compile(r"^(?P<head>[A-Za-z_][^;{}()\n]*\((?P<params>[^)]*)\)\s*)\{", re.MULTILINE)
_FMIN_FMAX = re.compile(
    r"(?:static )?casadi_real casadi_(?P<op>fmin|fmax)\(casadi_real x, casadi_real y\) \{.*?\n\}",
    re.DOTALL,
)
_NULL_ARG = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_NULL_RES = re.compile(r"if \(res\[(\d+)\]!=0\) ")
# A helper is one line ("... { return x*x;}") or a block ending in a line "}".
_HELPER = re.compile(
    r"^static casadi_real (casadi_\w+)\([^)]*\) \{(?:[^\n]*\}\n|.*?\n\}\n)",
    re.MULTILINE | re.DOTALL,
)
_BODY = re.compile(
    r"^/\* (?P<name>\w+):\(.*?\*/\nstatic int (?P<symbol>casadi_f\d+)\(.*?\n\}\n",
    re.MULTILINE | re.DOTALL,
)

_FLT_MIN = 1.17549435082228751e-38  # smallest normal float, FLT_MIN
_FLT_MAX = 3.40282346638528860e38  # largest finite float, FLT_MAX


def static_helpers(source: str) -> str:
    """CasADi's helpers (``casadi_sq``, ``casadi_fmax``, ...) made file-local (``static``)."""
    return re.sub(r"^casadi_real (casadi_\w+)\(", r"static casadi_real \1(", source, flags=re.M)


def void_unused_parameters(source: str) -> str:
    """Insert ``(void) name;`` for every parameter a function body never uses."""
    pieces: list[str] = []
    position = 0
    for match in _FUNCTION.finditer(source):
        end = source.find("\n}", match.end())
        body = source[match.end() : end if end >= 0 else len(source)]
        names = []
        for param in match.group("params").split(","):
            words = re.findall(r"[A-Za-z_]\w*", param)
            if words and words[-1] != "void" and len(words) > 1:
                names.append(words[-1])
        unused = [n for n in names if not re.search(rf"\b{n}\b", body)]
        pieces.append(source[position : match.end()])
        if unused:
            pieces.append(" " + " ".join(f"(void) {n};" for n in unused))
        position = match.end()
    pieces.append(source[position:])
    return "".join(pieces)


def ternary_min_max(source: str) -> str:
    """CasADi's ``casadi_fmin``/``casadi_fmax`` as ``x < y ? x : y`` (no library call)."""

    def replace(match: re.Match[str]) -> str:
        compare = "<" if match.group("op") == "fmin" else ">"
        return (
            f"static casadi_real casadi_{match.group('op')}(casadi_real x, casadi_real y) {{\n"
            f"  /* = C99 {match.group('op')} for non-NaN operands, without a library call */\n"
            f"  return x {compare} y ? x : y;\n}}"
        )

    return _FMIN_FMAX.sub(replace, source)


def float_literal(match: re.Match[str]) -> str:
    """The ``float`` spelling of the double literal in ``match.group(1)``."""
    value = float(match.group(1))
    if 0.0 < value < _FLT_MIN:
        # DBL_MIN guards (max(Phi, DBL_MIN)) would flush to 0 in float: use FLT_MIN,
        # the same "smallest normal number" in the target type.
        return "1.17549435e-38f"
    if value > _FLT_MAX:
        # With Phi = 0 (sgn, eq. (50)) the guard's reciprocal 1/DBL_MIN is baked in;
        # in float it would overflow (a compile error, or inf and then NaN at s = 0).
        # FLT_MAX keeps s * FLT_MAX finite-or-saturating and exactly 0 at s = 0.
        return "3.40282347e+38f"
    return f"{match.group(1)}f"


_CEIL_CALL = re.compile(r"(?<![\w.])ceil\(")
_CEIL_LIMIT = {"double": ("4503599627370496.0", "long long"), "float": ("8388608.0f", "long")}


def fast_ceil(source: str, real: str) -> str:
    """CasADi's ``ceil(x)`` calls as a file-local ``casadi_ceil`` without a library call.

    ``-O2`` leaves C99 ``ceil`` a library call on targets without a rounding
    instruction (Cortex-M4F, x86-64 before SSE4.1). The helper truncates through
    an integer conversion and adds 1 where that was below ``x``: the same value
    as ``ceil`` (up to the sign of a zero result) for ``|x| < 2^52`` (``2^23`` in
    float), where the conversion is exact; a larger ``x`` is an integer already
    and NaN is returned as is.
    """
    if not _CEIL_CALL.search(source):
        return source
    limit, integer = _CEIL_LIMIT[real]
    helper = (
        "/* = the C99 ceil of x, up to the sign of a zero result */\n"
        "static casadi_real casadi_ceil(casadi_real x) {\n"
        "  casadi_real t;\n"
        f"  if (!(x > -{limit} && x < {limit})) return x;  /* integral already, or NaN */\n"
        f"  t = (casadi_real) ({integer}) x;  /* rounded toward zero */\n"
        "  return t < x ? t + 1 : t;\n"
        "}\n\n"
    )
    body = _CEIL_CALL.sub("casadi_ceil(", source)
    first = body.find("static ")
    return body[:first] + helper + body[first:] if first >= 0 else helper + body


def drop_null_checks(source: str) -> str:
    """CasADi's ``arg[i] ? arg[i][j] : 0`` and ``if (res[i]!=0)``: the wrapper passes all."""
    return _NULL_RES.sub("", _NULL_ARG.sub(r"arg[\1][\2]", source))


_CASADI_SIGNATURE = (
    "(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {"
)


def direct_pointers(source: str, signatures: dict[str, tuple[Sequence[str], Sequence[str]]]) -> str:
    """CasADi's ``f(arg, res, iw, w, mem)`` bodies given one pointer per input and output.

    ``signatures`` maps a static symbol (``casadi_f0``) to its input and output
    names; ``arg[i][j]`` becomes ``in_<name>[j]`` and ``res[i][j]`` ``out_<name>[j]``,
    and the function returns ``void``. A caller then passes its own pointers
    instead of filling ``arg``/``res`` arrays on every call. Run before
    :func:`void_unused_parameters` (inputs a body does not read get their casts).

    Raises
    ------
    GeneratedCodeError
        If a body is not CasADi's signature, uses the work arrays ``iw``/``w`` or
        ``mem``, or indexes ``arg``/``res`` in another way.
    """
    for symbol, (inputs, outputs) in signatures.items():
        head = f"static int {symbol}{_CASADI_SIGNATURE}"
        start = source.find(head)
        if start < 0:
            raise GeneratedCodeError(f"{symbol}: not CasADi's (arg, res, iw, w, mem) signature")
        end = source.index("\n}\n", start) + 3
        body = source[start + len(head) : end]
        if re.search(r"\b(iw|w|mem)\b", body):
            raise GeneratedCodeError(f"{symbol}: uses CasADi's work arrays; pass arg/res")
        for array, prefix, names in (("arg", "in", inputs), ("res", "out", outputs)):
            for i, name in enumerate(names):
                body = body.replace(f"{array}[{i}][", f"{prefix}_{name}[")
        if re.search(r"\b(arg|res)\b", body):
            raise GeneratedCodeError(f"{symbol}: uses arg/res other than arg[i][j], res[i][j]")
        body = re.sub(r"\n  return 0;\n}\n$", "\n}\n", body)
        parameters = [f"const casadi_real *in_{name}" for name in inputs]
        parameters += [f"casadi_real *out_{name}" for name in outputs]
        signature = f"static void {symbol}(" + ", ".join(parameters) + ") {"
        source = source[:start] + signature + body + source[end:]
    return source


def single_precision(source: str) -> str:
    """``f`` suffixes on literals and the C99 ``float`` forms of math calls."""
    source = _MATH_CALL.sub(lambda m: f"{m.group(1)}f(", source)
    return _FLOAT_LITERAL.sub(float_literal, source)


def work_sizes(source: str, name: str) -> tuple[int, int, int, int]:
    """``(sz_arg, sz_res, sz_iw, sz_w)`` from the generated ``<name>_work`` function.

    The generated code keeps SX temporaries in local variables, so its ``sz_w``
    is smaller than the virtual machine's ``Function.sz_w()``; the generated
    ``_work`` is what the C needs.

    Raises
    ------
    GeneratedCodeError
        If CasADi's output has no such function or it does not set a size.
    """
    definition = re.search(rf"int {name}_work\([^)]*\)\s*\{{", source)
    if definition is None:
        raise GeneratedCodeError(f"CasADi generated no {name}_work function")
    start = definition.start()
    body = source[start : source.index("\n}", start)]
    values = []
    for field in ("arg", "res", "iw", "w"):
        match = re.search(rf"\*sz_{field} = (\d+);", body)
        if match is None:
            raise GeneratedCodeError(f"CasADi's {name}_work does not set sz_{field}")
        values.append(int(match.group(1)))
    return values[0], values[1], values[2], values[3]


def function_bodies(source: str) -> tuple[str, dict[str, str]]:
    """The computing core of a CasADi dump: its static helpers and ``casadi_f<k>`` bodies.

    Everything else CasADi prints (entry points, ``_work``, ``_n_in``, sparsity
    tables, version queries) is dropped, so the result has internal linkage
    throughout. Only the helpers the bodies call are kept (an unused
    ``static`` function is a warning).

    Returns
    -------
    code : str
        The helpers, then the bodies, in CasADi's order.
    symbols : dict
        Function name given to :class:`casadi.CodeGenerator` -> its static symbol
        (``"plant_step" -> "casadi_f0"``).

    Raises
    ------
    GeneratedCodeError
        If the dump holds no function body.
    """
    bodies = list(_BODY.finditer(source))
    if not bodies:
        raise GeneratedCodeError("CasADi's output has no static casadi_f<k> function body")
    text = "\n".join(m.group(0) for m in bodies)
    helpers = [
        m.group(0) for m in _HELPER.finditer(source) if re.search(rf"\b{m.group(1)}\(", text)
    ]
    symbols = {m.group("name"): m.group("symbol") for m in bodies}
    return "\n".join([*helpers, text]), symbols
