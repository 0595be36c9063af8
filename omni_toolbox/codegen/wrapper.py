"""``<api>.c``: CasADi's generated law and the stateful, fail-safe C API around it.

The wrapper is the only code with external linkage (``<api>_reset``,
``<api>_step`` and, with run-time parameters, ``<api>_set_parameters``).
Each checks its inputs and its results before it stores anything (status
codes of :data:`omni_toolbox.codegen.spec.STATUS_CODES`): a non-finite input
or result writes 0 V and keeps the state.

Finiteness is tested with ``v - v``, which is 0 for a finite ``v`` and NaN
for NaN or ``+-Inf``. The step, where time counts, tests one number: the
law's ``check`` output (:func:`omni_toolbox.codegen.rewrite.with_check_sum`),
the sum of all its inputs and results, computed inside the law where the
values are in registers. The sum is finite unless a value is not, or the sum
overflowed; only then are the values tested one by one, which decides between
``ERR_INPUT``, ``ERR_NUMERIC`` and (overflow alone) success.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from omni_toolbox import laws
from omni_toolbox.codegen.spec import (
    BOUNDARY_LAYER_LIMIT,
    PARAMETER_LOWER_BOUNDS,
    SAMPLE_TIME_RANGE,
    UNUSED_PARAMETERS,
    ApiSpec,
    comment_block,
    provenance,
    real_literal,
)
from omni_toolbox.codegen.trig import FAST_RANGE, sincos_text
from omni_toolbox.conventions import AXES
from omni_toolbox.signals import REFERENCE_LAYOUT

if TYPE_CHECKING:
    import casadi

__all__ = ["source_text"]


def _finite_helper(spec: ApiSpec) -> str:
    r, api = spec.real, spec.api
    return f"""/* 1 if every v[i] is finite: v - v is 0 for finite v and NaN for NaN or +-Inf.
   (Tested with ==, the comparison from which the proof, Frama-C Eva, learns v[i] is not NaN.) */
static int {api}_finite(const {r} *v, int n) {{
  int i;
  for (i = 0; i < n; ++i) {{
    if (!(v[i] - v[i] == 0)) return 0;
  }}
  return 1;
}}

"""


def _zero_outputs(spec: ApiSpec, indent: str) -> str:
    m = spec.macro
    return (
        f"{indent}for (i = 0; i < {m}_N_WHEELS; ++i) voltage[i] = 0;\n"
        f"{indent}for (i = 0; i < 3; ++i) s[i] = 0;\n"
    )


def _setter(spec: ApiSpec) -> str:
    """``<api>_derive`` (static: check p, compute q) and ``<api>_set_parameters``.

    ``p[i]`` must be finite; where the law reads it, also 0 (rho, Phi, damping
    gain) or within ``[sqrt(REAL_MIN), sqrt(REAL_MAX)]`` (a product of two such
    numbers neither overflows nor underflows to 0), and every derived ``q``
    finite. ``T_s`` within :data:`SAMPLE_TIME_RANGE`; with ``Phi > 0``,
    ``T_s rho < Phi`` (:data:`BOUNDARY_LAYER_LIMIT`).
    """
    api, r, m = spec.api, spec.real, spec.macro
    names = laws.LAW_PARAMETERS
    unused = UNUSED_PARAMETERS[spec.kind]
    kinds = ", ".join(
        "2" if n in unused else "1" if PARAMETER_LOWER_BOUNDS[n] == ">= 0" else "0" for n in names
    )
    big = real_literal(
        math.sqrt(3.4028234663852886e38 if r == "float" else 1.7976931348623157e308), r
    )
    small = real_literal(
        math.sqrt(1.1754943508222875e-38 if r == "float" else 2.2250738585072014e-308), r
    )
    ts = names.index("sample_time")
    low, high = (real_literal(v, r) for v in SAMPLE_TIME_RANGE)
    layer = ""
    if spec.info.boundary_layer:
        for a in AXES:
            rho, phi = names.index(f"rho_{a}"), names.index(f"phi_{a}")
            layer += (
                f"  if (p[{phi}] > 0 && !(p[{ts}] * p[{rho}] < "
                f"{real_literal(BOUNDARY_LAYER_LIMIT, r)} * p[{phi}])) {{\n"
                f"    return {spec.status('ERR_PARAMETER')};\n  }}\n"
            )
    return f"""/* 0: must be > 0, 1: may be 0 (rho, Phi, damping gain), 2: unused by this law. */
static const unsigned char {m}_PARAMETER_KIND[{m}_N_PARAMETERS] = {{ {kinds} }};

/* Check p (the header's ranges), compute q = setup(p), what the step multiplies by,
   and check that q is finite. */
static int {api}_derive(const {r} p[{m}_N_PARAMETERS], {r} q[{m}_N_DERIVED]) {{
  int i;
  for (i = 0; i < {m}_N_PARAMETERS; ++i) {{
    /* NaN and +-Inf fail v - v == 0. */
    if (!(p[i] - p[i] == 0)) return {spec.status("ERR_PARAMETER")};
    if ({m}_PARAMETER_KIND[i] == 2) continue;
    /* 0, or sqrt(REAL_MIN) <= p[i] <= sqrt(REAL_MAX); tested here on p[i] itself, from
       which the proof (Frama-C Eva) bounds it. */
    if (!(p[i] >= 0 && (p[i] == 0 || (p[i] >= {small} && p[i] <= {big})) &&
          (p[i] > 0 || {m}_PARAMETER_KIND[i] == 1))) {{
      return {spec.status("ERR_PARAMETER")};
    }}
  }}
  if (!(p[{ts}] >= {low} && p[{ts}] <= {high})) return {spec.status("ERR_PARAMETER")};
{layer}  {spec.code.symbol("setup")}(p, q);
  for (i = 0; i < {m}_N_DERIVED; ++i) {{
    if (!(q[i] - q[i] == 0)) return {spec.status("ERR_PARAMETER")};
  }}
  return {spec.status("OK")};
}}

int {api}_set_parameters({api}_state *st, const {r} p[{m}_N_PARAMETERS]) {{
  {r} q[{m}_N_DERIVED] = {{ 0 }};
  int i, status = {api}_derive(p, q);
  if (status != {spec.status("OK")}) return status;
  for (i = 0; i < {m}_N_PARAMETERS; ++i) st->p[i] = p[i];
  for (i = 0; i < {m}_N_DERIVED; ++i) st->q[i] = q[i];
  st->ready = 1;
  return {spec.status("OK")};
}}

"""


def _reset(spec: ApiSpec) -> str:
    api, r, m = spec.api, spec.real, spec.macro
    derive = ""
    declarations = f"  {r} x0[{m}_N_STATE] = {{ 0 }};\n  int i;\n"
    if spec.parametric:
        # A written st->p is judged first, whatever the inputs: q follows it as soon as it
        # passes (p and q always agree), and a refused one stops the step (st->ready).
        derive = (
            f"  status = {api}_derive(st->p, q);\n"
            f"  if (status != {spec.status('OK')}) {{\n"
            "    st->ready = 0;\n    return status;\n  }\n"
            f"  for (i = 0; i < {m}_N_DERIVED; ++i) st->q[i] = q[i];\n"
            "  st->ready = 1;\n"
        )
        declarations = (
            f"  {r} x0[{m}_N_STATE] = {{ 0 }}, q[{m}_N_DERIVED] = {{ 0 }};\n  int i, status;\n"
        )
    return (
        f"int {api}_reset({api}_state *st, const {r} pose[3], const {r} velocity[3],\n"
        f"    const {r} ref[9]) {{\n"
        + declarations
        + derive
        + f"  if (!{api}_finite(pose, 3) || !{api}_finite(velocity, 3) ||\n"
        + f"      !{api}_finite(ref, 9) ||\n"
        + f"      !{api}_heading_valid(ref[{REFERENCE_LAYOUT.index('theta_des')}], pose[2])) {{\n"
        + f"    return {spec.status('ERR_INPUT')};\n  }}\n"
        + f"  {spec.code.symbol('init')}({_arguments(spec.code.init)}, x0);\n"
        + f"  if (!{api}_finite(x0, {m}_N_STATE)) return {spec.status('ERR_NUMERIC')};\n"
        + f"  for (i = 0; i < {m}_N_STATE; ++i) st->x[i] = x0[i];\n"
        + f"  return {spec.status('OK')};\n}}\n\n"
    )


def _classify(spec: ApiSpec) -> str:
    """``<api>_classify``: the step's slow path, when the one sum is not finite.

    The elements of ``x_next`` the step stores come by value: with no address
    taken, the compiler keeps the law's next state in registers instead of
    writing it to the stack on every step.
    """
    api, r = spec.api, spec.real
    updates = spec.code.state_updates
    values = "".join(f", {r} x_next_{k}" for k in updates)
    tests = "".join(f"!(x_next_{k} - x_next_{k} == 0) || " for k in updates)
    return f"""/* What made the step's sum non-finite: an input, a result, or neither (overflow). */
static int {api}_classify(const {r} pose[3], const {r} velocity[3], const {r} ref[9],
    const {r} s[3]{values}) {{
  if (!{api}_finite(pose, 3) || !{api}_finite(velocity, 3) || !{api}_finite(ref, 9)) {{
    return {spec.status("ERR_INPUT")};
  }}
  if ({tests}!{api}_finite(s, 3)) {{
    return {spec.status("ERR_NUMERIC")};
  }}
  return {spec.status("OK")};
}}

"""


_LAW_ARGUMENTS = {
    "x": "st->x",
    "pose": "pose",
    "velocity": "velocity",
    "ref": "ref",
    "p": "st->p",
    "q": "st->q",
    "heading": "&heading",
    "trig": "trig",
}
"""What the step and the reset pass for each input of the law or the reset, by name."""


def _arguments(function: casadi.Function) -> str:
    """The C arguments for ``function``'s inputs, in its order (:data:`_LAW_ARGUMENTS`)."""
    return ", ".join(_LAW_ARGUMENTS[name] for name in function.name_in())


def _heading_helper(spec: ApiSpec) -> str:
    """``<api>_heading_valid`` (the reset's range test) and ``<api>_heading_error``.

    The valid headings: ``|theta| <= R`` (:data:`.trig.FAST_RANGE`, the step's
    ``sincos`` tests it) and ``|theta_des| <= R``, the latter tested only where
    the error needs the wrap: a ``theta_des`` within pi of a valid ``theta`` gives
    an exact error and is accepted (one comparison fewer per step).

    For the proof (:mod:`omni_toolbox.prove`, Frama-C Eva): Eva learns from
    ``fabs(v) <= R`` only that ``v`` is not infinite, and that ``v`` is not NaN only from
    an equality (``v == v``, true whenever ``fabs(v) <= R`` is). The wrap's test, on the
    rare path only, therefore adds ``theta_des == theta_des && theta == theta``, so that
    its ``ceil`` converts no NaN to ``long`` (``sincos`` converts nothing, :mod:`.trig`).
    The reset needs no such test: its finiteness tests (``v - v == 0``) and the
    ``fabs`` range tests leave ``ref[2] - pose[2]`` not NaN.
    """
    api, r = spec.api, spec.real
    pi = real_literal(math.pi, r)
    fabs, limit = _fabs(spec), _limit(spec)
    valid = f"""/* 1 for the valid headings of the header: |theta| <= R, and |theta_des| <= R or
   |theta_des - theta| < pi (R = {FAST_RANGE[spec.real]:g} rad, the cos/sin reduction's range). */
static int {api}_heading_valid({r} theta_des, {r} theta) {{
  return {fabs}(theta) <= {limit} &&
      ({fabs}(theta_des - theta) < {pi} || {fabs}(theta_des) <= {limit});
}}

"""
    if spec.code.functions.wrap is None:
        return valid
    return (
        valid
        + f"""/* *e = theta_des - theta wrapped to (-pi, pi] (conventions.wrap_angle): an
   error strictly inside, which the wrap returns unchanged (-0 as +0), costs one
   comparison; any other (+-pi included) goes through the wrap's CasADi code, after
   the range test of theta_des (0 returned, *e unset, if |theta_des| > R or NaN). */
static int {api}_heading_error({r} theta_des, {r} theta, {r} *e) {{
  *e = theta_des - theta;
  if ({fabs}(*e) < {pi}) {{
    *e += 0;
    return 1;
  }}
  if (!({fabs}(theta_des) <= {limit} && theta_des == theta_des && theta == theta)) return 0;
  {spec.code.symbol("wrap")}(&theta_des, &theta, e);
  return 1;
}}

"""
    )


def _fabs(spec: ApiSpec) -> str:
    return "fabsf" if spec.real == "float" else "fabs"


def _limit(spec: ApiSpec) -> str:
    """The largest valid ``|theta|``, ``|theta_des|`` (:data:`.trig.FAST_RANGE`), in C."""
    return real_literal(FAST_RANGE[spec.real], spec.real)


def _refused_parameters(spec: ApiSpec) -> str:
    """The step's first test with run-time parameters: a reset refused ``st->p``."""
    if not spec.parametric:
        return ""
    return (
        "  if (st->ready == 0) {  /* a reset refused st->p: nothing runs on it */\n"
        "    int i;\n"
        + _zero_outputs(spec, "    ")
        + f"    return {spec.status('ERR_PARAMETER')};\n  }}\n"
    )


def _step(spec: ApiSpec) -> str:
    api, r, m = spec.api, spec.real, spec.macro
    law = spec.code.functions.law
    heading = ""
    if "heading" in law.name_in():
        theta_des = REFERENCE_LAYOUT.index("theta_des")
        heading = f" ||\n      !{api}_heading_error(ref[{theta_des}], pose[2], &heading)"
    arguments = _arguments(law)
    range_test = f" || !{api}_heading_valid(ref[{REFERENCE_LAYOUT.index('theta_des')}], pose[2])"
    updated = "".join(f", x_next[{k}]" for k in spec.code.state_updates)
    return (
        f"int {api}_step({api}_state *st, const {r} pose[3], const {r} velocity[3],\n"
        f"    const {r} ref[9], {r} voltage[{m}_N_WHEELS], {r} s[3]) {{\n"
        + f"  {r} trig[2], x_next[{m}_N_STATE] = {{ 0 }}, sum = 0;\n"
        + f"  {r} heading;\n" * bool(heading)
        + _refused_parameters(spec)
        + "  /* A heading outside the valid range (NaN included) is an input error. */\n"
        + f"  if (!{api}_sincos(pose[2], trig){heading or range_test}) {{\n"
        + "    int i;\n"
        + _zero_outputs(spec, "    ")
        + f"    return {spec.status('ERR_INPUT')};\n  }}\n"
        + f"  {spec.code.symbol('law')}({arguments}, voltage, s, x_next, &sum);\n"
        + "  /* sum: of the inputs, the next state and s (the voltages are clipped to finite\n"
        + "     limits), as the law computes them. */\n"
        + f"  if (!{api}_finite(&sum, 1)) {{\n"
        + f"    int status = {api}_classify(pose, velocity, ref, s{updated});\n"
        + f"    if (status != {spec.status('OK')}) {{\n"
        + "      int i;\n"
        + _zero_outputs(spec, "      ")
        + "      return status;\n    }\n  }\n"
        + "".join(f"  st->x[{k}] = x_next[{k}];\n" for k in spec.code.state_updates)
        + f"  return {spec.status('OK')};\n}}\n"
    )


_CLIP_CONTRACTS = {
    "casadi_fmax": ("gt", "larger"),
    "casadi_fmin": ("lt", "smaller"),
}
"""CasADi's ``casadi_fmax``/``casadi_fmin`` (``x > y ? x : y``, ``x < y ? x : y``): the
comparison of their contract and the name of its first behavior."""


def clip_contracts(source: str, real: str) -> str:
    """ACSL contracts of the ``casadi_fmax``/``casadi_fmin`` that ``source`` (the CasADi
    section) defines, on prototypes placed before it.

    Each states the function exactly, case by case (the comparison true: ``x``; false,
    NaN included: ``y``), in the form Frama-C Eva reads: a case's result bounded on both
    sides and not NaN when ``y`` is not. Eva compares floats without removing NaN, so
    from the bodies it finds a clipped voltage possibly NaN (it never is: a NaN ``x``
    fails the comparison and gives ``y``); the proof (:mod:`omni_toolbox.prove`) has Eva
    use these contracts instead and WP prove them on the bodies.
    """
    text, t = "", real  # ACSL's comparisons of floats: \\lt_float, \\lt_double, ...
    for name, (compare, case) in _CLIP_CONTRACTS.items():
        if f"static casadi_real {name}(casadi_real x, casadi_real y) {{" not in source:
            continue
        text += (
            f"/*@ assigns \\result \\from x, y;\n"
            f"    behavior {case}:\n"
            f"      assumes !\\is_NaN(y) && \\{compare}_{t}(x, y);\n"
            f"      ensures !\\is_NaN(\\result) && \\ge_{t}(\\result, x)"
            f" && \\le_{t}(\\result, x);\n"
            "    behavior other:\n"
            f"      assumes !\\is_NaN(y) && !\\{compare}_{t}(x, y);\n"
            f"      ensures !\\is_NaN(\\result) && \\ge_{t}(\\result, y)"
            f" && \\le_{t}(\\result, y);\n"
            "    behavior nan:\n"
            "      assumes \\is_NaN(y);\n"
            "      ensures \\is_NaN(\\result);\n"
            "    complete behaviors;\n"
            "    disjoint behaviors;\n"
            "*/\n"
            f"static casadi_real {name}(casadi_real x, casadi_real y);\n\n"
        )
    if not text:
        return ""
    return (
        "/* The contracts of CasADi's clips in ACSL (Frama-C: `omni-toolbox export --prove`\n"
        "   has WP prove them on the bodies below, and Eva use them). */\n" + text
    )


def source_text(spec: ApiSpec) -> str:
    """``<api>.c``: CasADi's generated code and the stateful wrapper around it."""
    code, api, r = spec.code, spec.api, spec.real
    names = ", ".join(f"{name} ({symbol})" for name, symbol in code.symbols.items())
    lines = [
        *provenance(spec, f"{api}.c"),
        "",
        "The section between the CasADi markers is casadi.CodeGenerator output for",
        f"{names}, reduced to its static",
        "bodies and post-processed by omni_toolbox.codegen.postprocess (unused-parameter",
        "casts, fmin/fmax as comparisons"
        + (", single-precision literals and math calls)." if r == "float" else ")."),
        "Each function takes one pointer per input and output (CasADi's arg/res arrays",
        "and unused work arrays removed by postprocess.direct_pointers).",
        "Every function but the API declared in the header has internal linkage.",
    ]
    return (
        comment_block(lines)
        + f'#include "{api}.h"\n\n'
        + "#include <float.h>\n#include <math.h>\n\n"
        + f"#define casadi_real {r}\n#define casadi_int int\n\n"
        + clip_contracts(code.source, r)
        + f"/* ---- begin CasADi {spec.casadi_version} generated code ---- */\n"
        + code.source
        + "/* ---- end CasADi generated code ---- */\n\n"
        + sincos_text(api, r)
        + "\n"
        + _heading_helper(spec)
        + _finite_helper(spec)
        + (_setter(spec) if spec.parametric else "")
        + _reset(spec)
        + _classify(spec)
        + _step(spec)
    )
