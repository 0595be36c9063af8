"""CasADi C code of a control law from :mod:`omni_toolbox.laws`, made firmware-clean.

The law is the one symbolic definition of :mod:`omni_toolbox.laws` (the same
that :mod:`omni_toolbox.control` and the compiled simulator evaluate), reduced
to the outputs the C API returns (``voltage``, ``s``, ``x_next``), plus the
reset function ``x0(pose, velocity, ref)`` (eq. (22) for ISMC) and, with
run-time parameters, ``setup(p) -> q`` (what the law divides by). Before
printing, the SX functions are rewritten (:mod:`omni_toolbox.codegen.rewrite`):

* every division by a constant becomes a multiplication by the constant's
  reciprocal: constant folding leaves ``x / M``, ``s / Phi``, ``x / K_aw`` ...
  as thirteen divisions in the ISMC law, and ``-O2`` may not rewrite them
  itself (it is not exact). The results differ from the Python law by rounding
  only (at most an ulp or so per operation; the back-to-back test bounds the effect);
* with run-time parameters every division by an expression of ``p`` alone
  becomes a multiplication by an element of ``q = setup(p)``, computed once by
  ``<api>_set_parameters``/``<api>_reset``: the step divides by nothing;
* ``cos(theta)`` and ``sin(theta)`` become an input ``trig``, which the wrapper
  computes with one argument reduction (:mod:`omni_toolbox.codegen.trig`).

All functions are printed by :class:`casadi.CodeGenerator` into one
translation unit and then post-processed (:mod:`omni_toolbox.codegen.postprocess`),
for reasons CasADi's options do not cover:

* only CasADi's computing core is kept, its static ``casadi_f<k>`` bodies and
  the static helpers they call; its entry points, ``_work`` queries and
  sparsity tables are dropped, so nothing but the wrapper's API has external linkage;
* ``-Wextra -Werror`` rejects CasADi's unused ``iw``, ``w`` and ``mem``
  parameters: each unused parameter gets a ``(void)`` cast, so firmware builds
  with ``-Wmissing-prototypes``, ``-Wconversion`` or ``-Wdouble-promotion``
  (float) stay quiet too;
* with ``casadi_real = float`` CasADi still prints double literals and calls
  ``sin``/``cos``/``fmax``: literals get an ``f`` suffix and math calls their
  C99 ``float`` forms (``sinf``, ``fmaxf``, ...), so the arithmetic is single
  precision throughout, as on an FPU-less DSP with a software float library
  (a literal below ``FLT_MIN``, i.e. the ``DBL_MIN`` guard of ``max(Phi, DBL_MIN)``,
  becomes ``FLT_MIN``);
* the wrapper always passes every input and output, so CasADi's null-pointer
  tests ``arg[i] ? arg[i][j] : 0`` and ``if (res[i]!=0)`` in the law and reset
  bodies are dropped (about 5 % of the step's time);
* each body takes one pointer per input and output instead of CasADi's
  ``arg``/``res`` arrays and unused ``iw``/``w``/``mem``
  (:func:`~omni_toolbox.codegen.postprocess.direct_pointers`): the step passes
  its own pointers instead of filling two arrays on every call;
* ``ceil`` (of the heading wrap) becomes a file-local helper without a library
  call (:func:`~omni_toolbox.codegen.postprocess.fast_ceil`);
* CasADi's ``casadi_fmin``/``casadi_fmax`` call the C99 ``fmin``/``fmax``,
  which ``-O2`` (without ``-ffinite-math-only``) leaves as library calls. They
  are replaced by ``x < y ? x : y``. Both give the same value whenever neither
  operand is NaN; the wrapper rejects non-finite inputs before the law runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from omni_toolbox import laws
from omni_toolbox.codegen import postprocess, rewrite
from omni_toolbox.codegen.rewrite import reciprocal_divisions
from omni_toolbox.controllers import ControllerName
from omni_toolbox.conventions import POSE, wrap_angle
from omni_toolbox.exceptions import GeneratedCodeError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.signals import REFERENCE_LAYOUT

if TYPE_CHECKING:
    import casadi

__all__ = [
    "ExportKind",
    "GeneratedCode",
    "LawFunctions",
    "Real",
    "casadi_source",
    "count_operations",
    "export_functions",
    "reciprocal_divisions",
]

ExportKind = ControllerName
"""A controller :func:`omni_toolbox.controllers.names` lists as ``exportable``."""
Real = Literal["double", "float"]


@dataclass(frozen=True)
class LawFunctions:
    """The CasADi functions one export prints, after the rewrites of the module docstring.

    Attributes
    ----------
    law : casadi.Function
        ``(x, pose, velocity, ref[, p, q], trig) -> (voltage, s, x_next, check)``;
        ``trig = [cos(theta), sin(theta)]``, ``check`` the sum of every element of
        ``pose``, ``velocity``, ``ref``, ``x_next`` and ``s`` (finite unless one is not,
        or the sum overflows).
    init : casadi.Function
        ``(pose, velocity, ref[, p]) -> x0``.
    setup : casadi.Function or None
        ``(p) -> q`` with run-time parameters, else None.
    wrap : casadi.Function or None
        ``(theta_des, theta) -> e_theta``, the laws' wrapped heading error, when
        the law reads it from its ``heading`` input (before ``trig``); else None.
    """

    law: casadi.Function
    init: casadi.Function
    setup: casadi.Function | None
    wrap: casadi.Function | None = None

    @property
    def functions(self) -> tuple[casadi.Function, ...]:
        """The functions to print, in this order: law, init, setup and wrap (if any)."""
        extra = tuple(f for f in (self.setup, self.wrap) if f is not None)
        return (self.law, self.init, *extra)


@dataclass(frozen=True)
class GeneratedCode:
    """What CasADi produced for one law, ready to paste into ``<api>.c``.

    Attributes
    ----------
    source : str
        The CasADi code (post-processed; see the module docstring): static
        helpers and static bodies only.
    functions : LawFunctions
        The functions that were printed.
    symbols : dict
        CasADi function name -> its static C symbol; each has CasADi's signature
        ``int f(const real** arg, real** res, casadi_int* iw, real* w, int mem)``.
    work : tuple of 4 ints
        ``(sz_arg, sz_res, sz_iw, sz_w)``: the maximum over the functions of
        what CasADi's generated ``<name>_work`` reports; the wrapper sizes its
        local arrays with them.
    """

    source: str
    functions: LawFunctions
    symbols: dict[str, str]
    work: tuple[int, int, int, int]

    @property
    def law(self) -> casadi.Function:
        """The law that was printed."""
        return self.functions.law

    @property
    def init(self) -> casadi.Function:
        """The reset that was printed."""
        return self.functions.init

    @property
    def state_updates(self) -> tuple[int, ...]:
        """The elements of ``x`` the law changes (the others it passes through unchanged)."""
        kept = set(rewrite.passed_through(self.functions.law, "x_next", "x"))
        n = int(self.functions.law.size1_in("x"))
        return tuple(k for k in range(n) if k not in kept)

    @property
    def n_derived(self) -> int:
        """Size of ``q`` (0 without run-time parameters)."""
        setup = self.functions.setup
        return 0 if setup is None else int(setup.size1_out(0))

    def symbol(self, role: Literal["law", "init", "setup", "wrap"]) -> str:
        """The static C symbol of the law, the reset, the setup or the heading wrap."""
        function = getattr(self.functions, role)
        if function is None:
            raise GeneratedCodeError(f"this export has no {role} function")
        return self.symbols[function.name()]


def export_functions(
    kind: ExportKind,
    robot: RobotParams,
    gains: Gains,
    *,
    api: str,
    parametric: bool = False,
) -> LawFunctions:
    """The law, reset and (parametric) setup functions to print, named ``<api>_law`` etc.

    Baked (default): ``law(x, pose, velocity, ref, trig) -> (voltage, s, x_next)``
    with gains and nominal model as constants (:func:`omni_toolbox.laws.law_function`)
    and ``init(pose, velocity, ref) -> x0``. Parametric: the law takes ``p`` (in
    the order :data:`omni_toolbox.laws.LAW_PARAMETERS`) and ``q = setup(p)``
    before ``trig``; the reset takes ``p``. The rewrites of the module docstring
    are applied.

    Raises
    ------
    GeneratedCodeError
        If the reset divides by a parameter (the setup covers the law only).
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
    law = rewrite.reciprocal_divisions(
        ca.Function(
            f"{api}_law", symbols, [voltage, s, x_next], full.name_in(), ["voltage", "s", "x_next"]
        )
    )
    setup = None
    if parametric:
        law, setup = rewrite.hoist_parameter_divisions(law, parameter="p", name=f"{api}_setup")
    law, wrap = _shared_heading_error(law, api)
    law = rewrite.shared_trig(law, source="pose", element=POSE.index("theta"))
    theta = ("pose", POSE.index("theta"))
    derived: dict[str, tuple[tuple[str, int], ...]] = {"trig": (theta,)}
    if wrap is not None:
        derived["heading"] = (("ref", REFERENCE_LAYOUT.index("theta_des")), theta)
    law = rewrite.with_check_sum(
        law,
        inputs=("pose", "velocity", "ref"),
        outputs=("x_next", "s"),
        trusted=("x",),
        derived=derived,
    )
    init_symbols = [ca.SX.sym(reset.name_in(i), reset.size1_in(i)) for i in range(reset.n_in())]
    init = rewrite.reciprocal_divisions(
        ca.Function(f"{api}_init", init_symbols, reset.call(init_symbols), reset.name_in(), ["x0"])
    )
    if count_operations(init)["div"]:
        raise GeneratedCodeError(f"the reset of {kind} divides by a parameter")
    return LawFunctions(law=law, init=init, setup=setup, wrap=wrap)


def _shared_heading_error(
    law: casadi.Function, api: str
) -> tuple[casadi.Function, casadi.Function | None]:
    """The law reading ``wrap_angle(theta_des - theta)`` from an input ``heading``, and the wrap.

    The wrapper computes it with a fast path for an error already in ``(-pi, pi]``
    (which the wrap returns unchanged) and the wrap's own code otherwise.
    """
    import casadi as ca

    target, angle = ca.SX.sym("theta_des"), ca.SX.sym("theta")
    wrap = rewrite.reciprocal_divisions(
        ca.Function(
            f"{api}_wrap",
            [target, angle],
            [wrap_angle(target - angle, ceil=ca.ceil)],
            ["theta_des", "theta"],
            ["e_theta"],
        )
    )
    operands = (("ref", REFERENCE_LAYOUT.index("theta_des")), ("pose", POSE.index("theta")))
    law, found = rewrite.shared_subexpression(law, wrap, operands=operands, name="heading")
    return law, (wrap if found else None)


def casadi_source(functions: LawFunctions, *, api: str, real: Real) -> GeneratedCode:
    """Print ``functions`` with :class:`casadi.CodeGenerator` and post-process them."""
    import casadi as ca

    options = {
        "with_header": False,
        "with_export": False,
        "casadi_real": real,
        "casadi_int": "int",
        "verbose": False,
    }
    generator = ca.CodeGenerator(f"{api}_casadi", options)
    for function in functions.functions:
        generator.add(function)
    dump = generator.dump()
    sizes = [postprocess.work_sizes(dump, f.name()) for f in functions.functions]
    work = (
        max(s[0] for s in sizes),
        max(s[1] for s in sizes),
        max(s[2] for s in sizes),
        max(s[3] for s in sizes),
    )
    source = postprocess.drop_null_checks(postprocess.ternary_min_max(dump))
    source, symbols = postprocess.function_bodies(postprocess.static_helpers(source))
    source = postprocess.direct_pointers(
        source,
        {symbols[f.name()]: (f.name_in(), f.name_out()) for f in functions.functions},
    )
    source = postprocess.fast_ceil(postprocess.void_unused_parameters(source), real)
    if real == "float":
        source = postprocess.single_precision(source)
    return GeneratedCode(source=source, functions=functions, symbols=symbols, work=work)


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
