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

from omni_toolbox.codegen.spec import (
    PARAMETER_LOWER_BOUNDS,
    ApiSpec,
    comment_block,
    provenance,
    real_literal,
)
from omni_toolbox.codegen.trig import sincos_text
from omni_toolbox.signals import REFERENCE_LAYOUT

__all__ = ["source_text"]


def _finite_helper(spec: ApiSpec) -> str:
    r, api = spec.real, spec.api
    return f"""/* 1 if every v[i] is finite: v - v is 0 for finite v and NaN for NaN or +-Inf. */
static int {api}_finite(const {r} *v, int n) {{
  int i;
  for (i = 0; i < n; ++i) {{
    if (!(v[i] - v[i] <= 0)) return 0;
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


def _work_arrays(spec: ApiSpec) -> str:
    m = spec.macro
    return (
        f"  const casadi_real *arg[{m}_SZ_ARG] = {{ 0 }};\n"
        f"  casadi_real *res[{m}_SZ_RES] = {{ 0 }};\n"
        f"  casadi_int iw[{m}_SZ_IW];\n  casadi_real w[{m}_SZ_W];\n"
    )


def _setter(spec: ApiSpec) -> str:
    """``<api>_derive`` (static: check p, compute q) and ``<api>_set_parameters``."""
    api, r, m = spec.api, spec.real, spec.macro
    zero_ok = ", ".join(
        "1" if PARAMETER_LOWER_BOUNDS[n] == ">= 0" else "0" for n in PARAMETER_LOWER_BOUNDS
    )
    maximum = "FLT_MAX" if r == "float" else "DBL_MAX"
    return f"""/* 1 where p[i] may be 0 (rho, Phi, damping gain), 0 where it must be > 0. */
static const unsigned char {m}_ZERO_ALLOWED[{m}_N_PARAMETERS] = {{ {zero_ok} }};

/* Check p and compute q = setup(p), the reciprocals the step multiplies by. */
static int {api}_derive(const {r} p[{m}_N_PARAMETERS], {r} q[{m}_N_DERIVED]) {{
{_work_arrays(spec)}  int i;
  for (i = 0; i < {m}_N_PARAMETERS; ++i) {{
    /* NaN fails every comparison; +-Inf fails the first. */
    if (!(p[i] <= {maximum} && (p[i] > 0 || ({m}_ZERO_ALLOWED[i] && p[i] >= 0)))) {{
      return {spec.status("ERR_PARAMETER")};
    }}
  }}
  arg[0] = p;
  res[0] = q;
  (void) {spec.code.symbol("setup")}(arg, res, iw, w, 0);
  return {api}_finite(q, {m}_N_DERIVED) ? {spec.status("OK")} : {spec.status("ERR_PARAMETER")};
}}

int {api}_set_parameters({api}_state *st, const {r} p[{m}_N_PARAMETERS]) {{
  {r} q[{m}_N_DERIVED] = {{ 0 }};
  int i, status = {api}_derive(p, q);
  if (status != {spec.status("OK")}) return status;
  for (i = 0; i < {m}_N_PARAMETERS; ++i) st->p[i] = p[i];
  for (i = 0; i < {m}_N_DERIVED; ++i) st->q[i] = q[i];
  return {spec.status("OK")};
}}

"""


def _reset(spec: ApiSpec) -> str:
    api, r, m = spec.api, spec.real, spec.macro
    derive = ""
    store_q = ""
    declarations = f"  {r} x0[{m}_N_STATE] = {{ 0 }};\n  int i;\n"
    if spec.parametric:
        derive = (
            f"  status = {api}_derive(st->p, q);\n"
            f"  if (status != {spec.status('OK')}) return status;\n"
            "  arg[3] = st->p;\n"
        )
        store_q = f"  for (i = 0; i < {m}_N_DERIVED; ++i) st->q[i] = q[i];\n"
        declarations = (
            f"  {r} x0[{m}_N_STATE] = {{ 0 }}, q[{m}_N_DERIVED] = {{ 0 }};\n  int i, status;\n"
        )
    return (
        f"int {api}_reset({api}_state *st, const {r} pose[3], const {r} velocity[3],\n"
        f"    const {r} ref[9]) {{\n"
        + _work_arrays(spec)
        + declarations
        + f"  if (!{api}_finite(pose, 3) || !{api}_finite(velocity, 3) ||\n"
        + f"      !{api}_finite(ref, 9)) {{\n"
        + f"    return {spec.status('ERR_INPUT')};\n  }}\n"
        + derive
        + "  arg[0] = pose;\n  arg[1] = velocity;\n  arg[2] = ref;\n  res[0] = x0;\n"
        + f"  (void) {spec.code.symbol('init')}(arg, res, iw, w, 0);\n"
        + f"  if (!{api}_finite(x0, {m}_N_STATE)) return {spec.status('ERR_NUMERIC')};\n"
        + f"  for (i = 0; i < {m}_N_STATE; ++i) st->x[i] = x0[i];\n"
        + store_q
        + f"  return {spec.status('OK')};\n}}\n\n"
    )


def _classify(spec: ApiSpec) -> str:
    """``<api>_classify``: the step's slow path, when the one sum is not finite."""
    api, r, m = spec.api, spec.real, spec.macro
    return f"""/* What made the step's sum non-finite: an input, a result, or neither (overflow). */
static int {api}_classify(const {r} pose[3], const {r} velocity[3], const {r} ref[9],
    const {r} x_next[{m}_N_STATE], const {r} s[3]) {{
  if (!{api}_finite(pose, 3) || !{api}_finite(velocity, 3) || !{api}_finite(ref, 9)) {{
    return {spec.status("ERR_INPUT")};
  }}
  if (!{api}_finite(x_next, {m}_N_STATE) || !{api}_finite(s, 3)) {{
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
"""What the step passes for each input of the law, by the law's input names."""


def _heading_helper(spec: ApiSpec) -> str:
    """``<api>_heading_error``: the law's wrapped heading error, with a fast path."""
    if spec.code.functions.wrap is None:
        return ""
    api, r = spec.api, spec.real
    pi = real_literal(math.pi, r)
    fabs = "fabsf" if r == "float" else "fabs"
    return f"""/* e_theta = theta_des - theta wrapped to (-pi, pi] (conventions.wrap_angle): an
   error strictly inside, which the wrap returns unchanged (-0 as +0), costs one
   comparison; any other (+-pi included) goes through the wrap's CasADi code. */
static {r} {api}_heading_error({r} theta_des, {r} theta) {{
  const casadi_real *arg[{spec.macro}_SZ_ARG] = {{ 0 }};
  casadi_real *res[{spec.macro}_SZ_RES] = {{ 0 }};
  casadi_int iw[{spec.macro}_SZ_IW];
  casadi_real w[{spec.macro}_SZ_W];
  {r} e = theta_des - theta;
  if ({fabs}(e) < {pi}) return e + 0;
  arg[0] = &theta_des;
  arg[1] = &theta;
  res[0] = &e;
  (void) {spec.code.symbol("wrap")}(arg, res, iw, w, 0);
  return e;
}}

"""


def _step(spec: ApiSpec) -> str:
    api, r, m = spec.api, spec.real, spec.macro
    law = spec.code.functions.law
    heading = ""
    if "heading" in law.name_in():
        theta_des = REFERENCE_LAYOUT.index("theta_des")
        heading = f"  {r} heading = {api}_heading_error(ref[{theta_des}], pose[2]);\n"
    arguments = "".join(
        f"  arg[{i}] = {_LAW_ARGUMENTS[name]};\n" for i, name in enumerate(law.name_in())
    )
    return (
        f"int {api}_step({api}_state *st, const {r} pose[3], const {r} velocity[3],\n"
        f"    const {r} ref[9], {r} voltage[{m}_N_WHEELS], {r} s[3]) {{\n"
        + _work_arrays(spec)
        + f"  {r} trig[2], x_next[{m}_N_STATE] = {{ 0 }}, sum = 0;\n"
        + heading
        + f"  {api}_sincos(pose[2], trig);\n"
        + arguments
        + "  res[0] = voltage;\n  res[1] = s;\n  res[2] = x_next;\n  res[3] = &sum;\n"
        + f"  (void) {spec.code.symbol('law')}(arg, res, iw, w, 0);\n"
        + "  /* sum: of the inputs, the next state and s (the voltages are clipped to finite\n"
        + "     limits), as the law computes them. */\n"
        + f"  if (!{api}_finite(&sum, 1)) {{\n"
        + f"    int status = {api}_classify(pose, velocity, ref, x_next, s);\n"
        + f"    if (status != {spec.status('OK')}) {{\n"
        + "      int i;\n"
        + _zero_outputs(spec, "      ")
        + "      return status;\n    }\n  }\n"
        + "".join(f"  st->x[{k}] = x_next[{k}];\n" for k in spec.code.state_updates)
        + f"  return {spec.status('OK')};\n}}\n"
    )


def source_text(spec: ApiSpec) -> str:
    """``<api>.c``: CasADi's generated code and the stateful wrapper around it."""
    code, api, r, m = spec.code, spec.api, spec.real, spec.macro
    sz_arg, sz_res, sz_iw, sz_w = code.work
    names = ", ".join(f"{name} ({symbol})" for name, symbol in code.symbols.items())
    lines = [
        *provenance(spec, f"{api}.c"),
        "",
        "The section between the CasADi markers is casadi.CodeGenerator output for",
        f"{names}, reduced to its static",
        "bodies and post-processed by omni_toolbox.codegen.postprocess (unused-parameter",
        "casts, fmin/fmax as comparisons"
        + (", single-precision literals and math calls)." if r == "float" else ")."),
        "Work array sizes are those CasADi's *_work functions reported at generation time.",
        "Every function but the API declared in the header has internal linkage.",
    ]
    return (
        comment_block(lines)
        + f'#include "{api}.h"\n\n'
        + "#include <float.h>\n#include <math.h>\n\n"
        + f"#define casadi_real {r}\n#define casadi_int int\n\n"
        + f"/* ---- begin CasADi {spec.casadi_version} generated code ---- */\n"
        + code.source
        + "/* ---- end CasADi generated code ---- */\n\n"
        + f"#define {m}_SZ_ARG {max(sz_arg, 1)}\n#define {m}_SZ_RES {max(sz_res, 1)}\n"
        + f"#define {m}_SZ_IW {max(sz_iw, 1)}\n#define {m}_SZ_W {max(sz_w, 1)}\n\n"
        + sincos_text(api, r)
        + "\n"
        + _heading_helper(spec)
        + _finite_helper(spec)
        + (_setter(spec) if spec.parametric else "")
        + _reset(spec)
        + _classify(spec)
        + _step(spec)
    )
