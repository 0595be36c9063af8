"""``<api>.h`` and ``<api>.c`` of a fixed-point export (integer-only C99).

The API mirrors the floating-point export: ``int <api>_reset(st, pose, velocity,
ref)`` and ``int <api>_step(st, pose, velocity, ref, voltage, s)`` return
``<MACRO>_OK`` (0) or a nonzero status, with the same status macros; the arrays
are ``int32_t`` in the formats the header lists, with conversion macros.
"""

from __future__ import annotations

from omni_toolbox.codegen.fixed import trig
from omni_toolbox.codegen.fixed.emit import node_table, program_body, sincos_text
from omni_toolbox.codegen.fixed.law import FixedLaw
from omni_toolbox.conventions import AXES, POSE, REFERENCE, VELOCITY, wheel_names

__all__ = ["STATUS", "fixed_header_text", "fixed_source_text"]

STATUS = {
    "OK": (0, "success"),
    "ERR_INPUT": (
        1,
        "an input or error outside the declared operating range: every voltage (and s)"
        " is 0, the state is unchanged",
    ),
    "ERR_NUMERIC": (2, "not returned by the fixed-point export (integers cannot be NaN)"),
    "ERR_PARAMETER": (3, "not returned by the fixed-point export (parameters are baked in)"),
}
"""Status macros ``<MACRO>_<name>``: the values and names of the floating-point export."""


def _q(frac: int | None) -> str:
    return "binary angle" if frac is None else f"Q{frac}"


def _formats(law: FixedLaw, macro: str) -> tuple[list[str], str]:
    """Comment lines and macros of the API formats."""
    lines = ["Formats (value = integer / 2^frac; binary angle: 2^32 counts = one turn):"]
    macros = []
    names = {"pose": POSE, "velocity": VELOCITY, "ref": REFERENCE}
    for array, fracs in law.input_fracs.items():
        items = ", ".join(f"{n} {_q(f)}" for n, f in zip(names[array], fracs, strict=True))
        lines.append(f"  {array:<9}: {items}")
        for j, frac in enumerate(fracs):
            if frac is not None:
                macros.append(f"#define {macro}_{array.upper()}_FRAC_{j} {frac}")
    wheels = ", ".join(wheel_names(len(law.step.outputs["voltage"])))
    lines.append(
        f"  voltage  : [{wheels}] Q{law.voltage_frac}, saturated at +-{law.voltage_limit:g} V"
    )
    lines.append(
        "  s        : " + ", ".join(f"{a} Q{f}" for a, f in zip(AXES, law.s_fracs, strict=True))
    )
    states = ", ".join(f"Q{f}" for f in law.state_fracs[:3])
    lines.append(f"  st->acc  : int e per axis, int64 {states} (m s, m s, rad s)")
    if law.kind == "ismc":
        lines.append(
            "  st->s0   : s0 of eq. (22) per axis, "
            + ", ".join(f"Q{f}" for f in law.state_fracs[3:])
        )
    macros.append(f"#define {macro}_VOLTAGE_FRAC {law.voltage_frac}")
    for j, frac in enumerate(law.s_fracs):
        macros.append(f"#define {macro}_S_FRAC_{j} {frac}")
    return lines, "\n".join(macros) + "\n"


def fixed_header_text(law: FixedLaw, *, api: str, provenance: list[str], sample_time: float) -> str:
    """``<api>.h`` of the fixed-point export."""
    m = api.upper()
    kind = law.kind
    format_lines, format_macros = _formats(law, m)
    integral = ", ".join(f"{b:.4g}" for b in law.integral_bounds)
    lines = [
        *provenance,
        "",
        "FIXED POINT: integer arithmetic only (int32 values, int64 products and integral",
        "accumulators). Each signal's Q format was chosen by interval analysis of the law's",
        "CasADi instruction list over this declared operating range:",
        *law.box.lines(),
        "and the voltage limit. Inside it no intermediate value can leave its format. A call",
        "whose |e| (after the wrap), velocity, reference velocity or acceleration is outside",
        f"it returns {m}_ERR_INPUT with 0 V and s = 0 and leaves the state unchanged. The",
        "integral accumulators saturate at +-" + integral + " (m s, m s, rad s);",
        "sat(s/Phi) compares s with +-Phi in s's own format before any scaling.",
        "",
        "Heading: a binary angle (int32, 2^32 counts = 2 pi, any number of turns wraps",
        "by itself). The heading error theta_des - theta is the wrapped difference, in",
        "[-pi, pi): (pi - 0.01, -pi + 0.01) acts exactly like (pi - 0.01, pi + 0.01).",
        f"sin/cos: a {len(trig.TABLE)}-entry quarter-wave table (Q30) with linear interpolation;",
        f"largest error {trig.max_error():.2e}.",
        "",
        *format_lines,
        "Arrays: pose[3] = [x, y, theta], velocity[3], ref[9] = [P_des, P_des', P_des''],",
        "voltage[N_WHEELS], s[3] (order as in the floating-point export; SI units).",
        "Convert with the *_FRAC macros: integer = round(value * 2^FRAC), e.g.",
        f"  {m}_TO_FIXED(0.25, {m}_POSE_FRAC_0) is 0.25 m; {m}_TO_ANGLE(turns) is a heading.",
        "",
        f"Sample time T_s = {sample_time:g} s ({m}_SAMPLE_TIME_US us): call *_step once every T_s.",
        "",
        "Pointers: st, pose, velocity, ref and voltage must be valid and not overlap the",
        "outputs; s may be NULL. The functions keep no static data (reentrant).",
        "",
        "Status: every function returns 0 (" + m + "_OK) or a nonzero code below.",
    ]
    status = "\n".join(f"#define {m}_{k} {v}  /* {text} */" for k, (v, text) in STATUS.items())
    fields = ["    int64_t acc[3];  /* int e per axis, formats above */"]
    init = "{ { 0, 0, 0 }"
    if kind == "ismc":
        fields.append("    int32_t s0[3];   /* s0 of eq. (22) per axis */")
        init += ", { 0, 0, 0 }"
    init += " }"
    from omni_toolbox.codegen.spec import comment_block

    t_us = round(sample_time * 1e6)
    return (
        comment_block(lines)
        + f"#ifndef {m}_H\n#define {m}_H\n\n#include <stdint.h>\n\n"
        + '#ifdef __cplusplus\nextern "C" {\n#endif\n\n'
        + status
        + "\n\n"
        + f"#define {m}_N_WHEELS {len(law.step.outputs['voltage'])}\n"
        + f"#define {m}_N_STATE {law.n_state}\n"
        + f"#define {m}_SAMPLE_TIME_US {t_us}\n"
        + format_macros
        + "\n/* Conversions: a real value (of the caller's type) to an integer of Q frac, and\n"
        + "   back; a heading in turns (rad / (2 pi)) to a binary angle. */\n"
        + f"#define {m}_TO_FIXED(value, frac) ((int32_t) ((value) * (INT64_C(1) << (frac))))\n"
        + f"#define {m}_FROM_FIXED(type, integer, frac) \\\n"
        + "    ((type) (integer) / (type) (INT64_C(1) << (frac)))\n"
        + f"#define {m}_TO_ANGLE(turns) \\\n"
        + "    ((int32_t) (uint32_t) (int64_t) ((turns) * INT64_C(4294967296)))\n\n"
        + "/* Plain data, no pointers: copy it, keep it in static or stack memory. */\n"
        + "typedef struct {\n"
        + "\n".join(fields)
        + f"\n}} {api}_state;\n\n"
        + f"#define {m}_STATE_INIT {init}\n\n"
        + (
            "/* Start the controller at this instant: afterwards s = 0 (eq. (22)). */\n"
            if kind == "ismc"
            else "/* Start the controller at this instant: int e = 0. */\n"
        )
        + f"int {api}_reset({api}_state *st, const int32_t pose[3], const int32_t velocity[3],\n"
        + "    const int32_t ref[9]);\n\n"
        + "/* One sample: the voltages and s at this sample, then the integral advances. */\n"
        + f"int {api}_step({api}_state *st, const int32_t pose[3], const int32_t velocity[3],\n"
        + f"    const int32_t ref[9], int32_t voltage[{m}_N_WHEELS], int32_t s[3]);\n\n"
        + "#ifdef __cplusplus\n}\n#endif\n\n"
        + f"#endif /* {m}_H */\n"
    )


def fixed_source_text(law: FixedLaw, *, api: str, provenance: list[str]) -> str:
    """``<api>.c`` of the fixed-point export."""
    from omni_toolbox.codegen.spec import comment_block

    m = api.upper()
    n_wheels = len(law.step.outputs["voltage"])
    lines = [
        *provenance,
        "",
        "Integer-only C99 lowered from the CasADi instruction list by",
        "omni_toolbox.codegen.fixed (interval analysis, a Q format per value). Relies on",
        "arithmetic >> of negative values and modulo conversion to int32_t (GCC, Clang).",
        "",
        "Formats of the step's values (value = n / 2^Q, range from the analysis):",
        *node_table(law),
    ]
    n_state = law.n_state
    step_source = {
        "x": "st->acc[{}]",
        "pose": "pose[{}]",
        "velocity": "velocity[{}]",
        "ref": "ref[{}]",
    }
    if law.kind == "ismc":
        step_source["x"] = "st->acc[{}]"
    zero = [
        " ".join(f"voltage[{j}] = 0;" for j in range(n_wheels)),
        "if (s != 0) { s[0] = 0; s[1] = 0; s[2] = 0; }",
    ]
    store = [f"  voltage[{j}] = {{voltage{j}}};" for j in range(n_wheels)]
    store += ["  if (s != 0) {", *(f"    s[{j}] = {{s{j}}};" for j in range(3)), "  }"]
    store += [f"  st->acc[{j}] = {{x_next{j}}};" for j in range(3)]
    store += [f"  st->s0[{j - 3}] = {{x_next{j}}};" for j in range(3, n_state)]
    step = program_body(
        law.step,
        outputs=("voltage", "s", "x_next"),
        source=step_source,
        status_input=f"{m}_ERR_INPUT",
        zero=zero,
        store=store,
    )
    # The stored s0 is an input of the step: read it from its field.
    for j in range(3, n_state):
        step = step.replace(f"st->acc[{j}]", f"st->s0[{j - 3}]")
    reset_store = [f"  st->acc[{j}] = 0;" for j in range(3)]
    reset_store += [f"  st->s0[{j - 3}] = {{x0{j}}};" for j in range(3, n_state)]
    reset = program_body(
        law.reset,
        outputs=("x0",),
        source=step_source,
        status_input=f"{m}_ERR_INPUT",
        zero=[],
        store=reset_store,
    )
    return (
        comment_block(lines)
        + f'#include "{api}.h"\n\n'
        + sincos_text()
        + "\n"
        + f"int {api}_reset({api}_state *st, const int32_t pose[3], const int32_t velocity[3],\n"
        + "    const int32_t ref[9]) {\n"
        + "  (void) pose; (void) velocity; (void) ref;\n"
        + reset
        + f"  return {m}_OK;\n}}\n\n"
        + f"int {api}_step({api}_state *st, const int32_t pose[3], const int32_t velocity[3],\n"
        + f"    const int32_t ref[9], int32_t voltage[{m}_N_WHEELS], int32_t s[3]) {{\n"
        + step
        + f"  return {m}_OK;\n}}\n"
    )
