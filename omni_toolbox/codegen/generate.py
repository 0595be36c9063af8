"""CasADi C code of a control law from :mod:`omni_toolbox.laws`, made firmware-clean.

The law is the one symbolic definition of :mod:`omni_toolbox.laws` (the same
that :mod:`omni_toolbox.control` and the compiled simulator evaluate), reduced
to the outputs the C API returns (``voltage``, ``s``, ``x_next``), plus the
reset function ``x0(pose, velocity, ref)`` (eq. (22) for ISMC). Both are
printed by :class:`casadi.CodeGenerator` into one translation unit and then
post-processed, for reasons CasADi's options do not cover:

* ``-Wextra -Werror`` rejects CasADi's unused ``iw``, ``w`` and ``mem``
  parameters: each unused parameter gets a ``(void)`` cast; CasADi's helpers
  (``casadi_sq``, ...) become ``static`` and its entry points get the
  prototypes of its ``with_header`` output, so firmware builds with
  ``-Wmissing-prototypes``, ``-Wconversion`` or ``-Wdouble-promotion`` (float)
  stay quiet too;
* with ``casadi_real = float`` CasADi still prints double literals and calls
  ``sin``/``cos``/``fmax``: literals get an ``f`` suffix and math calls their
  C99 ``float`` forms (``sinf``, ``fmaxf``, ...), so the arithmetic is single
  precision throughout, as on an FPU-less DSP with a software float library
  (a literal below ``FLT_MIN``, i.e. the ``DBL_MIN`` guard of ``max(Phi, DBL_MIN)``,
  becomes ``FLT_MIN``);
* before printing, every division by a constant in the SX graph becomes a
  multiplication by the constant's reciprocal (:func:`reciprocal_divisions`):
  constant folding leaves ``x / M``, ``s / Phi``, ``x / K_aw`` ... as thirteen
  divisions in the ISMC law, and ``-O2`` may not rewrite them itself (it is not
  exact). The results differ from the Python law by rounding only (at most an
  ulp or so per operation; the back-to-back test bounds the effect);
* the wrapper always passes every input and output, so CasADi's null-pointer
  tests ``arg[i] ? arg[i][j] : 0`` and ``if (res[i]!=0)`` in the law and reset
  bodies are dropped (about 5 % of the step's time);
* CasADi's ``casadi_fmin``/``casadi_fmax`` call the C99 ``fmin``/``fmax``,
  which ``-O2`` (without ``-ffinite-math-only``) leaves as library calls. They
  are replaced by ``x < y ? x : y``. Both give the same value whenever neither
  operand is NaN; in these laws one operand is always a constant (the bounds
  of ``sat``, ``DBL_MIN`` and the voltage limit).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from omni_toolbox import laws
from omni_toolbox.codegen import postprocess
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

if TYPE_CHECKING:
    import casadi

__all__ = [
    "ExportKind",
    "GeneratedCode",
    "Real",
    "casadi_source",
    "count_operations",
    "export_functions",
    "reciprocal_divisions",
]

ExportKind = Literal["ismc", "pid"]
Real = Literal["double", "float"]


@dataclass(frozen=True)
class GeneratedCode:
    """What CasADi produced for one law, ready to paste into ``<api>.c``.

    Attributes
    ----------
    source : str
        The CasADi code (post-processed; see the module docstring).
    law_name, init_name : str
        The C entry points, CasADi's signature
        ``int name(const real** arg, real** res, casadi_int* iw, real* w, int mem)``.
    law, init : casadi.Function
        The functions that were generated.
    work : tuple of 4 ints
        ``(sz_arg, sz_res, sz_iw, sz_w)`` = the maximum over both functions of
        what the generated ``<name>_work`` reports; the wrapper sizes its local
        arrays with them.
    """

    source: str
    law_name: str
    init_name: str
    law: casadi.Function
    init: casadi.Function
    work: tuple[int, int, int, int]


def export_functions(
    kind: ExportKind,
    robot: RobotParams,
    gains: Gains,
    *,
    api: str,
    parametric: bool = False,
) -> tuple[casadi.Function, casadi.Function]:
    """The law and reset functions to print, named ``<api>_law`` and ``<api>_init``.

    Baked (default): ``law(x, pose, velocity, ref) -> (voltage, s, x_next)`` with
    gains and nominal model as constants (:func:`omni_toolbox.laws.law_function`)
    and ``init(pose, velocity, ref) -> x0``. Parametric: both take a last input
    ``p`` in the order :data:`omni_toolbox.laws.LAW_PARAMETERS`. Divisions by
    constants are turned into multiplications (:func:`reciprocal_divisions`).
    """
    import casadi as ca

    if parametric:
        full = laws.parametric_law_function(kind, robot.wheel_angles)
        reset = laws.parametric_initial_state_function(kind)
    else:
        full = laws.law_function(kind, robot, gains)
        reset = laws.initial_state_function(kind, robot, gains)
    symbols = [ca.SX.sym(full.name_in(i), full.size1_in(i)) for i in range(full.n_in())]
    voltage, s, x_next = full.call(symbols)[:3]
    law = reciprocal_divisions(
        ca.Function(
            f"{api}_law", symbols, [voltage, s, x_next], full.name_in(), ["voltage", "s", "x_next"]
        )
    )
    init_symbols = [ca.SX.sym(reset.name_in(i), reset.size1_in(i)) for i in range(reset.n_in())]
    init = reciprocal_divisions(
        ca.Function(f"{api}_init", init_symbols, reset.call(init_symbols), reset.name_in(), ["x0"])
    )
    return law, init


def reciprocal_divisions(function: casadi.Function) -> casadi.Function:
    """``function`` with each ``x / c`` (``c`` a nonzero constant) rebuilt as ``x * (1/c)``.

    The SX algorithm is replayed instruction by instruction with
    ``SX.unary``/``SX.binary``; everything else is unchanged.
    """
    import casadi as ca

    inputs = function.sx_in()
    outputs = [ca.SX.zeros(function.sparsity_out(i)) for i in range(function.n_out())]
    work: dict[int, casadi.SX] = {}
    constant: dict[int, float] = {}
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        args = function.instruction_input(k)
        out = function.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outputs[out[0]][out[1]] = work[args[0]]
            continue
        value: float | None = None
        if op == ca.OP_CONST:
            value = float(function.instruction_constant(k))
            result = ca.SX(value)
        elif op == ca.OP_INPUT:
            result = inputs[args[0]][args[1]]
        elif op == ca.OP_DIV and constant.get(args[1], 0.0) != 0.0:
            result = work[args[0]] * (1.0 / constant[args[1]])
        elif len(args) == 1:
            result = ca.SX.unary(op, work[args[0]])
        else:
            result = ca.SX.binary(op, work[args[0]], work[args[1]])
        # Work slots are reused: the output may overwrite an operand, so update last.
        work[out[0]] = result
        if value is None:
            constant.pop(out[0], None)
        else:
            constant[out[0]] = value
    return ca.Function(function.name(), inputs, outputs, function.name_in(), function.name_out())


def _prototypes(law: casadi.Function, init: casadi.Function, options: dict[str, Any]) -> str:
    """CasADi's declarations of its entry points (its ``with_header`` output), one per line.

    Put before the code they keep ``-Wmissing-prototypes`` builds quiet.
    """
    import tempfile

    import casadi as ca

    name = str(options["name"])
    generator = ca.CodeGenerator(
        name, {k: v for k, v in options.items() if k != "name"} | {"with_header": True}
    )
    generator.add(law)
    generator.add(init)
    with tempfile.TemporaryDirectory() as scratch:
        generator.generate(scratch + "/")
        header = Path(scratch, f"{name}.h").read_text()
    lines = [line for line in header.splitlines() if re.match(r"^[A-Za-z].*\);$", line)]
    return "/* CasADi's declarations of the functions below */\n" + "\n".join(lines) + "\n\n"


def casadi_source(
    law: casadi.Function, init: casadi.Function, *, api: str, real: Real
) -> GeneratedCode:
    """Print ``law`` and ``init`` with :class:`casadi.CodeGenerator` and post-process them.

    The generator is named ``<api>_casadi``, so CasADi's internal symbols are
    ``<api>_casadi_f0`` etc. and two exports (ISMC and PID) link together.
    """
    import casadi as ca

    options = {
        "with_header": False,
        "with_export": False,
        "casadi_real": real,
        "casadi_int": "int",
        "verbose": False,
    }
    generator = ca.CodeGenerator(f"{api}_casadi", options)
    generator.add(law)
    generator.add(init)
    source = postprocess.static_helpers(generator.dump())
    source = postprocess.drop_null_checks(postprocess.ternary_min_max(source))
    source = _prototypes(law, init, {**options, "name": f"{api}_casadi"}) + source
    source = postprocess.void_unused_parameters(source)
    if real == "float":
        source = postprocess.single_precision(source)
    sizes = [
        postprocess.work_sizes(source, law.name()),
        postprocess.work_sizes(source, init.name()),
    ]
    work = (
        max(sizes[0][0], sizes[1][0]),
        max(sizes[0][1], sizes[1][1]),
        max(sizes[0][2], sizes[1][2]),
        max(sizes[0][3], sizes[1][3]),
    )
    return GeneratedCode(
        source=source,
        law_name=law.name(),
        init_name=init.name(),
        law=law,
        init=init,
        work=work,
    )


_ARITHMETIC = {
    "OP_ADD": "add",
    "OP_SUB": "add",
    "OP_NEG": "add",
    "OP_MUL": "mul",
    "OP_TWICE": "mul",
    "OP_SQ": "mul",
    "OP_DIV": "div",
    "OP_INV": "div",
    "OP_FMIN": "compare",
    "OP_FMAX": "compare",
    "OP_FABS": "compare",
    "OP_SIGN": "compare",
    "OP_SIN": "trig",
    "OP_COS": "trig",
    "OP_SQRT": "sqrt",
}


def count_operations(function: casadi.Function) -> dict[str, int]:
    """Floating-point operations of an SX function, from its instruction list.

    Every instruction of the SX algorithm is classified by its CasADi opcode:
    ``add`` (add, subtract, negate), ``mul`` (multiply, square, twice),
    ``div``, ``compare`` (fmin, fmax, fabs, sign), ``trig`` (sin, cos),
    ``sqrt`` and ``other``; loads of inputs and constants and stores of outputs
    are not operations. ``total`` is their sum.
    """
    import casadi as ca

    names = {getattr(ca, n): _ARITHMETIC[n] for n in _ARITHMETIC if hasattr(ca, n)}
    not_counted = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    counts = dict.fromkeys(("add", "mul", "div", "compare", "trig", "sqrt", "other"), 0)
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        if op in not_counted:
            continue
        counts[names.get(op, "other")] += 1
    counts["total"] = sum(counts.values())
    return counts
