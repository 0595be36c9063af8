"""``<api>.h`` and ``<api>.c`` of a fixed-point export (integer-only C99).

The API mirrors the floating-point export: ``int <api>_reset(st, pose, velocity,
ref)`` and ``int <api>_step(st, pose, velocity, ref, voltage, s)`` return
``<MACRO>_OK`` (0) or a nonzero status, with the same status macros; the arrays
are ``int32_t`` in the formats the header lists, with conversion macros.
"""

from __future__ import annotations

from omni_toolbox import controllers
from omni_toolbox.codegen.fixed.c_text.emit import node_table, program_body
from omni_toolbox.codegen.fixed.c_text.helpers import mul_helpers, sincos_text, status_contract
from omni_toolbox.codegen.fixed.c_text.parameter_text import (
    derive_text,
    parameter_comment,
    parameter_macros,
)
from omni_toolbox.codegen.fixed.checks.accuracy import VOLTAGE_TARGET, Accuracy
from omni_toolbox.codegen.fixed.lowering import trig
from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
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

_PARAMETER_STATUS = (
    3,
    "an element of p outside its declared range, or T_s rho >= Phi: set_parameters leaves"
    " the state unchanged; reset marks it, and step returns this (0 V) until set_parameters"
    " succeeds or a reset accepts p",
)


def _reset_effect(kind: str) -> str:
    """What a reset establishes (the registry's ``reset``), as the header's comment says it."""
    info = controllers.controller(kind)
    return f"afterwards {info.reset}" if "s0" in info.fields else info.reset


def _status(law: FixedLaw) -> dict[str, tuple[int, str]]:
    if law.parameters is None:
        return STATUS
    return {**STATUS, "ERR_PARAMETER": _PARAMETER_STATUS}


def _q(frac: int | None) -> str:
    return "binary angle" if frac is None else f"Q{frac}"


def _formats(law: FixedLaw, macro: str) -> tuple[list[str], str]:
    """Comment lines and macros of the API formats."""
    lines = ["Formats (value = integer / 2^frac; binary angle: 2^32 counts = one turn):"]
    macros = []
    names = {"pose": POSE, "velocity": VELOCITY, "ref": REFERENCE}
    for array, fracs in law.input_fracs.items():
        if array not in names:
            continue  # p and q: parameter_text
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
    if "s0" in controllers.controller(law.kind).fields:
        lines.append(
            "  st->s0   : s0 of eq. (22) per axis, "
            + ", ".join(f"Q{f}" for f in law.state_fracs[3:])
        )
    macros.append(f"#define {macro}_VOLTAGE_FRAC {law.voltage_frac}")
    for j, frac in enumerate(law.s_fracs):
        macros.append(f"#define {macro}_S_FRAC_{j} {frac}")
    return lines, "\n".join(macros) + "\n"


def _saturation_line(law: FixedLaw) -> str:
    if law.parameters is None:
        return "sat(s/Phi) compares s with +-Phi in s's own format before any scaling."
    return "sat(s/Phi): s (1/Phi) formed exactly in int64, compared with +-1 before any shift."


def _accuracy_lines(law: FixedLaw, accuracy: Accuracy | None) -> list[str]:
    products = (
        "exact products (the 15-bit constants of the fast lowering cost too much here)"
        if law.precise
        else "fast products (some constants cut to 15 bits where the error allows)"
    )
    if accuracy is None:
        return [f"Accuracy: not measured; {products}."]
    verdict = "below" if accuracy.meets_target else "ABOVE (narrow the declared ranges)"
    return [
        f"Accuracy (measured on random inputs, not proven): {accuracy.line()};",
        f"{verdict} the {VOLTAGE_TARGET * 1e3:g} mV target on these inputs, the drift over"
        f" {accuracy.held_seconds:g} s of held inputs included (omni-toolbox export",
        f"--hold-duration declares another duration); {products}.",
    ]


def fixed_header_text(
    law: FixedLaw,
    *,
    api: str,
    provenance: list[str],
    sample_time: float,
    accuracy: Accuracy | None,
) -> str:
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
        "whose position (x, y of pose or ref), |e| (after the wrap), velocity, reference",
        f"velocity or acceleration is outside it returns {m}_ERR_INPUT with 0 V and s = 0",
        "and leaves the state unchanged (both positions are checked before e = ref - pose",
        "is formed, so e is exact). The integral accumulators saturate at",
        "+-" + integral + " (m s, m s, rad s);",
        _saturation_line(law),
        "",
        *_accuracy_lines(law, accuracy),
        "",
        *([*parameter_comment(law, api), ""] if law.parameters is not None else []),
        "Heading: a binary angle (int32, 2^32 counts = 2 pi, any number of turns wraps",
        "by itself). The heading error theta_des - theta is the wrapped difference, in",
        "[-pi, pi): (pi - 0.01, -pi + 0.01) acts exactly like (pi - 0.01, pi + 0.01).",
        f"sin/cos: a {len(trig.table(law.trig_bits))}-entry quarter-wave table (Q30) with"
        " cubic interpolation;",
        f"largest error {trig.max_error(law.trig_bits):.2e} (sampled at segment"
        " edges and on grids; at most 1 % below an exhaustive search).",
        "",
        *format_lines,
        "Arrays: pose[3] = [x, y, theta], velocity[3], ref[9] = [P_des, P_des', P_des''],",
        "voltage[N_WHEELS], s[3] (order as in the floating-point export; SI units).",
        "Convert with the *_FRAC macros: integer = round(value * 2^FRAC), e.g.",
        f"  {m}_TO_FIXED(0.25, {m}_POSE_FRAC_0) is 0.25 m; {m}_TO_ANGLE(turns) is a heading.",
        "",
        f"Sample time T_s = {sample_time:g} s ({m}_SAMPLE_TIME_US us): call *_step once every T_s.",
        "",
        "Pointers: st, pose, velocity, ref, voltage and s must be valid (none may be NULL,",
        "s included) and the outputs must not overlap an input, each other or the state.",
        "The functions keep no static data (reentrant).",
        "",
        "Status: every function returns 0 (" + m + "_OK) or a nonzero code below.",
    ]
    status = "\n".join(
        f"#define {m}_{k} {v}  /* {text} */" for k, (v, text) in _status(law).items()
    )
    # What the step reads most comes first: a Cortex-M0 load reaches 124 bytes past the
    # state's address in one instruction (q, s0 and acc, then the start of p: the ISMC's
    # gains; the PID's and the voltage limit lie beyond, one more instruction each).
    members: list[tuple[str, str]] = []
    vector = law.parameters is not None
    if vector:
        members.append(
            (
                f"    int32_t q[{m}_N_DERIVED];  /* derived from p by set_parameters */",
                f"{m}_DEFAULT_DERIVED",
            )
        )
    if "s0" in controllers.controller(kind).fields:
        members.append(("    int32_t s0[3];   /* s0 of eq. (22) per axis */", "{ 0, 0, 0 }"))
    members.append(("    int64_t acc[3];  /* int e per axis, formats above */", "{ 0, 0, 0 }"))
    if vector:
        members += [
            (
                f"    int32_t p[{m}_N_PARAMETERS];  /* gains and nominal model, above */",
                f"{m}_DEFAULT_PARAMETERS",
            ),
            ("    int32_t ready;  /* 1: p passed and q follows it; 0: a reset refused p */", "1"),
        ]
    fields = [field for field, _ in members]
    init = "{ " + ", ".join(value for _, value in members) + " }"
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
        + (parameter_macros(law, m) if law.parameters is not None else "")
        + "\n/* Conversions: a real value (of the caller's type) to the integer of Q frac nearest\n"
        + "   to it (halves away from zero), and back; a heading in turns (rad / (2 pi)) to a\n"
        + "   binary angle. */\n"
        + f"#define {m}_TO_FIXED(value, frac) \\\n"
        + "    ((int32_t) ((((int64_t) ((value) * (INT64_C(1) << ((frac) + 1)))) \\\n"
        + "    + ((value) < 0 ? -1 : 1)) / 2))\n"
        + f"#define {m}_FROM_FIXED(type, integer, frac) \\\n"
        + "    ((type) (integer) / (type) (INT64_C(1) << (frac)))\n"
        + f"#define {m}_TO_ANGLE(turns) \\\n"
        + "    ((int32_t) (uint32_t) (int64_t) ((turns) * INT64_C(4294967296)))\n\n"
        + "/* Plain data, no pointers: copy it, keep it in static or stack memory. */\n"
        + "typedef struct {\n"
        + "\n".join(fields)
        + f"\n}} {api}_state;\n\n"
        + f"#define {m}_STATE_INIT {init}\n\n"
        + f"/* Start the controller at this instant: {_reset_effect(kind)}."
        + (
            f"\n   {m}_ERR_INPUT leaves the controller state unchanged, but p and q follow a"
            "\n   written st->p that passes (reset checks st->p first). */\n"
            if law.parameters is not None
            else " */\n"
        )
        + f"int {api}_reset({api}_state *st, const int32_t pose[3], const int32_t velocity[3],\n"
        + "    const int32_t ref[9]);\n\n"
        + "/* One sample: the voltages and s at this sample, then the integral advances. */\n"
        + status_contract(
            m, len(law.step.outputs["voltage"]), round(law.voltage_limit * 2**law.voltage_frac)
        )
        + f"int {api}_step({api}_state *st, const int32_t pose[3], const int32_t velocity[3],\n"
        + f"    const int32_t ref[9], int32_t voltage[{m}_N_WHEELS], int32_t s[3]);\n\n"
        + (
            "/* Check p (ranges above) and store it with q; ERR_PARAMETER leaves st unchanged.\n"
            "   p may point to st->p. */\n"
            f"int {api}_set_parameters({api}_state *st, const int32_t p[{m}_N_PARAMETERS]);\n\n"
            if law.parameters is not None
            else ""
        )
        + "#ifdef __cplusplus\n}\n#endif\n\n"
        + f"#endif /* {m}_H */\n"
    )


def _halves_variants(law: FixedLaw) -> set[tuple[int, int]]:
    """``(shift, variant)`` of each ``fx_mul`` that the programs of ``law`` call."""
    programs = (law.step, law.reset, *(() if law.setup is None else (law.setup,)))
    nodes = [n for program in programs for n in program.nodes]
    return (
        {(n.value[0], n.value[1]) for n in nodes if n.op == "mul" and n.value}
        | {(n.value[1], n.value[2]) for n in nodes if n.op == "angerr" and n.value[2]}
        | {
            (n.value[0] + n.value[2], n.value[3])
            for n in nodes
            if n.op == "satmul" and len(n.value) == 4
        }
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
        "arithmetic >> of negative values (GCC, Clang; implementation-defined in C99): the",
        "first typedef below fails to compile without. The heading error wraps without",
        "converting a uint32_t above INT32_MAX (w < 2^31 ? (int32_t) w : -(int32_t) ~w - 1);",
        "the second typedef checks the modulo conversion to int32_t of the header's TO_ANGLE",
        "and of an fx_mul_S from 16-bit halves with a two-word middle term.",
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
        "p": "st->p[{}]",
        "q": "st->q[{}]",
    }
    if "s0" in controllers.controller(law.kind).fields:
        step_source["x"] = "st->acc[{}]"
    zero = [
        " ".join(f"voltage[{j}] = 0;" for j in range(n_wheels)),
        "s[0] = 0; s[1] = 0; s[2] = 0;",
    ]
    store = [f"  voltage[{j}] = {{voltage{j}}};" for j in range(n_wheels)]
    store += [f"  s[{j}] = {{s{j}}};" for j in range(3)]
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
    # A reset that stores nothing from the inputs does not read them.
    stores = "s0" in controllers.controller(law.kind).fields
    derive = "" if stores else "  (void) pose; (void) velocity; (void) ref;\n"
    if law.parameters is not None:
        # q follows st->p as soon as st->p passes (set_parameters of st->p itself), so that
        # p and q always agree; a refused st->p stops the step until set_parameters or a
        # reset accepts p.
        derive += (
            f"  if ({api}_set_parameters(st, st->p) != {m}_OK) {{\n"
            f"    st->ready = 0;\n    return {m}_ERR_PARAMETER;\n  }}\n"
        )
        zero_outputs = "\n".join(f"    {z}" for z in zero)
        step = (
            f"  if (st->ready == 0) {{\n{zero_outputs}\n    return {m}_ERR_PARAMETER;\n  }}\n"
            + step
        )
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
        + "/* A negative array size (a compile error) unless >> of a negative value is an\n"
        + "   arithmetic shift and uint32_t -> int32_t converts modulo 2^32. */\n"
        + f"typedef char {api}_arithmetic_shift[(-8 >> 1) == -4 ? 1 : -1];\n"
        + f"typedef char {api}_modulo_conversion"
        + "[(int32_t) UINT32_C(0xFFFFFFFF) == -1 ? 1 : -1];\n\n"
        + (mul_helpers(variants) + "\n" if (variants := _halves_variants(law)) else "")
        + sincos_text(law.trig_bits)
        + "\n"
        + (derive_text(law, api) + "\n" if law.parameters is not None else "")
        + f"int {api}_reset({api}_state *st, const int32_t pose[3], const int32_t velocity[3],\n"
        + "    const int32_t ref[9]) {\n"
        + derive
        + reset
        + f"  return {m}_OK;\n}}\n\n"
        + f"int {api}_step({api}_state *st, const int32_t pose[3], const int32_t velocity[3],\n"
        + f"    const int32_t ref[9], int32_t voltage[{m}_N_WHEELS], int32_t s[3]) {{\n"
        + step
        + f"  return {m}_OK;\n}}\n"
    )
