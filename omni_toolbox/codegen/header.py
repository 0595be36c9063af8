"""``<api>.h``: the documented public API of one export."""

from __future__ import annotations

import math

import numpy as np

from omni_toolbox import laws
from omni_toolbox.codegen.spec import (
    PARAMETER_LOWER_BOUNDS,
    PARAMETER_UNITS,
    SAMPLE_TIME_RANGE,
    STATUS_CODES,
    UNUSED_PARAMETERS,
    ApiSpec,
    comment_block,
    provenance,
    real_literal,
)
from omni_toolbox.codegen.trig import FAST_RANGE
from omni_toolbox.conventions import AXES, POSE, VELOCITY, wheel_names
from omni_toolbox.signals import REFERENCE_LAYOUT

__all__ = ["header_text"]


def _gain_values(spec: ApiSpec) -> list[tuple[str, str]]:
    """``(name, "x, y, theta")`` of each per-axis gain the law reads: its design values in ``p``."""
    p = dict(zip(laws.LAW_PARAMETERS, laws.law_parameters(spec.robot, spec.gains), strict=True))
    return [(name, ", ".join(f"{p[f'{name}_{a}']:.17g}" for a in AXES)) for name in spec.info.gains]


def _orders(spec: ApiSpec) -> list[str]:
    degrees = ", ".join(f"{math.degrees(a):g}" for a in spec.robot.wheel_angles)
    return [
        "Units are SI; angles in rad. Array orders (omni_toolbox.conventions):",
        f"  pose[3]      = [{', '.join(POSE)}]  m, m, rad: measured world-frame P_w",
        f"  velocity[3]  = [{', '.join(VELOCITY)}]  m/s, m/s, rad/s: measured P_w'",
        f"  ref[9]       = [{', '.join(REFERENCE_LAYOUT.elements_of('position'))},",
        f"                  {', '.join(REFERENCE_LAYOUT.elements_of('velocity'))},",
        f"                  {', '.join(REFERENCE_LAYOUT.elements_of('acceleration'))}]",
        "                 = [P_des, P_des', P_des''] (eq. (29) and derivatives)",
        f"  voltage[{spec.n_wheels}]   = [{', '.join(wheel_names(spec.n_wheels))}]  V,"
        f" saturated at +-{spec.robot.voltage_limit:g} V;",
        f"                 wheel i drives along body angle d_i = {degrees} deg",
        f"  s[3]         = per axis [{', '.join(AXES)}]: {spec.info.s_meaning}",
        f"  st->x[{spec.n_state}]     = [{', '.join(laws.state_names(spec.kind))}]",
        "Signs: e = P_des - P_w (eq. (30)); U enters eq. (35) with a minus sign.",
    ]


def _numbers(spec: ApiSpec) -> list[str]:
    lines = [
        f"Timing: call *_step exactly once every T_s = {spec.macro}_SAMPLE_TIME (below);",
        "the integral is advanced by forward Euler over T_s (with back-calculation",
        "anti-windup, see omni_toolbox.laws).",
        "",
        "Gains per axis (x, y, theta), SI:",
    ]
    for name, values in _gain_values(spec):
        lines.append(f"  {name:<7} = [{values}]")
    if spec.info.gain_rule:
        lines.append(f"  and {spec.info.gain_rule}")
    if spec.gains.robot is not None and spec.gains.robot != spec.robot:
        lines += ["", "NOTE: the gains record names a different design robot than the one below."]
    if spec.gains.certified is False:
        reason = (spec.gains.certificate or "").removeprefix("not certified: ")
        lines += [
            "",
            f"NOT CERTIFIED: {reason}.",
            "|s| <= Phi and the error bounds are not guaranteed with these gains.",
        ]
    elif spec.gains.certified is True and spec.gains.certificate:
        # The claim covers one timing: firmware that applies the command a sample late is
        # outside it (docs/certificate.md).
        lines += ["", f"CERTIFIED: {spec.gains.certificate.removeprefix('certified ')}."]
    lines += ["", "Nominal robot of eq. (35) (the model the law inverts):"]
    for name, value in spec.robot.to_dict().items():
        lines.append(f"  {name:<20} = {value}")
    lines.append(f"  force_gain           = {spec.robot.force_gain:.17g}  N/V")
    lines.append(f"  damping_gain         = {spec.robot.damping_gain:.17g}  N s/m")
    return lines


def _parameter_lines(spec: ApiSpec) -> list[str]:
    if not spec.parametric:
        return []
    limits = "FLT" if spec.real == "float" else "DBL"
    return [
        "",
        f"st->p[{len(laws.LAW_PARAMETERS)}] holds gains and nominal model in this order",
        "(omni_toolbox.laws.LAW_PARAMETERS), each finite and in the range shown;",
        f"{spec.macro}_STATE_INIT holds the design values above. Change p only through",
        f"{spec.api}_set_parameters (or write st->p, then call {spec.api}_reset): both",
        "check p and precompute in st->q what the step would otherwise divide by. A reset",
        "that refuses a written st->p marks the state: every step then returns",
        f"{spec.macro}_ERR_PARAMETER with 0 V until set_parameters succeeds or a reset",
        "accepts p. A p written without either is not checked at all.",
        "With run-time parameters T_s is p[sample_time] (design value",
        f"{spec.macro}_SAMPLE_TIME).",
        "Ranges: every element finite; each one this law reads 0 where shown (>= 0) or",
        f"between sqrt({limits}_MIN) and sqrt({limits}_MAX) (so that what the step",
        "computes from them neither overflows nor underflows); "
        f"{SAMPLE_TIME_RANGE[0]:g} s <= T_s <= {SAMPLE_TIME_RANGE[1]:g} s;",
        *(
            [
                "rho = 0 turns the switching term off; Phi = 0 is the sgn of eq. (50) (no",
                "boundary layer); Phi > 0 needs T_s rho / Phi < 1, the boundary layer's",
                "stability rule with one sample of delay (omni_toolbox.gains.DEFAULT_KAPPA).",
            ]
            if spec.info.boundary_layer
            else []
        ),
        "Elements marked 'unused' keep the vector layout; this law ignores them (any",
        "finite value).",
        *(
            f"  p[{i:2d}] {name:<14} "
            + (
                f"unused ({PARAMETER_UNITS[name]})"
                if name in UNUSED_PARAMETERS[spec.kind]
                else f"{PARAMETER_LOWER_BOUNDS[name]:<5} {PARAMETER_UNITS[name]}"
            )
            for i, name in enumerate(laws.LAW_PARAMETERS)
        ),
    ]


def _rules(spec: ApiSpec) -> list[str]:
    api, m = spec.api, spec.macro
    lines = [
        "Heading: the heading error e_theta = theta_des - theta enters the law wrapped to",
        "(-pi, pi] (omni_toolbox.conventions.wrap_angle, as in the Python controllers and",
        "the simulator), so theta and theta_des may each be wrapped or not:",
        "theta = pi - 0.01 with theta_des = -pi + 0.01 is an error of +0.02 rad, not",
        "0.02 - 2 pi. Valid headings: |theta| <= "
        + f"{FAST_RANGE[spec.real]:g} rad and |theta_des| <= {FAST_RANGE[spec.real]:g} rad",
        "(the range of the one shared cos/sin argument reduction); a theta_des within pi",
        "of a valid theta is accepted as well (its error is exact). Outside, reset and",
        f"step return {m}_ERR_INPUT like a non-finite input (0 V, state unchanged).",
        "",
        "Status: every function returns 0 (" + m + "_OK) or one of the nonzero codes below.",
        f"On {m}_ERR_INPUT or {m}_ERR_NUMERIC the step writes 0 V to every wheel",
        "(and 0 to s) and leaves the state exactly as it was, so the next good step",
        "continues as if the bad call had not happened; no call stores a non-finite state.",
        "",
        "Pointers: every argument must point to valid memory of the size shown; none may",
        "be NULL (not checked). voltage and s must not overlap each other, an input or",
        "*st; the inputs may overlap each other.",
        "",
        "Code rules: C99, no malloc, no global or static data written at run time;",
        f"reentrant: all controller memory is the plain-data {api}_state. Build without",
        "-ffast-math / -ffinite-math-only: the non-finite checks need IEEE comparisons.",
        "",
        "Usage:",
        f"  {api}_state st = {m}_STATE_INIT;",
        f"  {api}_reset(&st, pose, velocity, ref);        at t = 0: {spec.info.reset}",
        "  every T_s:",
        f"  if ({api}_step(&st, pose, velocity, ref, voltage, s) != {m}_OK) {{ ... }}",
    ]
    return lines


def _status_macros(spec: ApiSpec) -> str:
    returned = "OK, ERR_INPUT, ERR_NUMERIC" + (", ERR_PARAMETER" if spec.parametric else "")
    lines = [f"/* Status codes: every function returns one of {returned}. */"]
    for name, (value, meaning) in STATUS_CODES.items():
        if name == "ERR_PARAMETER" and not spec.parametric:
            # Defined so that code written for both variants compiles; never returned here.
            meaning = "not returned by this export (its parameters are fixed at generation)"
        lines.append(f"#define {spec.status(name)} {value}  /* {meaning} */")
    return "\n".join(lines) + "\n\n"


def _state_struct(spec: ApiSpec) -> str:
    r, api, m = spec.real, spec.api, spec.macro
    fields = [f"    {r} x[{m}_N_STATE];  /* controller state, order above */"]
    defaults = ""
    init = "{ { 0 } }"
    if spec.parametric:
        fields.append(f"    {r} p[{m}_N_PARAMETERS];  /* gains and nominal model, order above */")
        fields.append(f"    {r} q[{m}_N_DERIVED];  /* derived from p by set_parameters/reset */")
        fields.append("    int ready;  /* 1: p passed and q follows it; 0: a reset refused p */")
        values = laws.law_parameters(spec.robot, spec.gains)
        derived = np.asarray(spec.code.functions.setup(values)).ravel()  # type: ignore[misc]
        body = ", \\\n    ".join(real_literal(v, r) for v in values)
        derived_body = ", \\\n    ".join(real_literal(v, r) for v in derived)
        defaults = (
            f"\n/* The design values of p, and of q derived from them. */\n"
            f"#define {m}_DEFAULT_PARAMETERS {{ \\\n    {body} }}\n"
            f"#define {m}_DEFAULT_DERIVED {{ \\\n    {derived_body} }}\n"
        )
        init = f"{{ {{ 0 }}, {m}_DEFAULT_PARAMETERS, {m}_DEFAULT_DERIVED, 1 }}"
    return (
        "/* Plain data, no pointers: copy it, keep it in static or stack memory. */\n"
        + "typedef struct {\n"
        + "\n".join(fields)
        + f"\n}} {api}_state;\n"
        + defaults
        + f"\n/* A state with x = 0{' and p = the design values' if spec.parametric else ''}. */\n"
        + f"#define {m}_STATE_INIT {init}\n\n"
    )


_REAL_MAX = {"float": 3.4028234663852886e38, "double": 1.7976931348623157e308}


def _status_contract(spec: ApiSpec) -> str:
    """The ACSL contract of ``<api>_step``'s status (a C compiler reads a comment).

    A nonzero status leaves every voltage and ``s`` at 0; status 0 gives finite voltages
    within the limit: baked, ``+-<PREFIX>_VOLTAGE_LIMIT``; with run-time parameters the
    largest limit ``set_parameters`` accepts, ``sqrt(FLT_MAX)`` (``sqrt(DBL_MAX)``), the
    bound that holds whatever accepted ``p`` (the law clips to ``st->p``'s own limit, a
    bound relative to ``p`` that the interval analysis cannot state).
    ``omni-toolbox export --prove`` (:mod:`omni_toolbox.prove`) has Frama-C Eva prove both
    at every call.
    """
    m, n = spec.macro, spec.n_wheels
    limit = f"{m}_VOLTAGE_LIMIT"
    if spec.parametric:  # the largest p[voltage_limit] set_parameters accepts
        limit = real_literal(math.sqrt(_REAL_MAX[spec.real]), spec.real)
    zero = [f"voltage[{i}] == 0" for i in range(n)] + [f"s[{i}] == 0" for i in range(3)]
    within = [f"\\is_finite(voltage[{i}])" for i in range(n)] + [
        f"-{limit} <= voltage[{i}] <= {limit}" for i in range(n)
    ]
    join = "\n      && "
    return (
        "/* The status contract in ACSL (Frama-C; `omni-toolbox export --prove` proves it)."
        + (
            f"\n   The bound is the largest limit {spec.api}_set_parameters accepts,"
            f" sqrt({'FLT' if spec.real == 'float' else 'DBL'}_MAX);\n"
            "   each voltage is also within st->p's own limit (the law clips to it)."
            if spec.parametric
            else ""
        )
        + " */\n"
        + f"/*@ ensures refused: \\result != {m}_OK\n      ==> {join.join(zero)};\n"
        + f"    ensures within_limit: \\result == {m}_OK\n      ==> {join.join(within)};\n"
        + "*/\n"
    )


def _prototypes(spec: ApiSpec) -> str:
    r, api, m = spec.real, spec.api, spec.macro
    text = (
        f"/* Start (or restart) the controller at this instant: afterwards "
        f"{spec.info.reset}.\n"
        f"   {m}_ERR_INPUT/{m}_ERR_NUMERIC: st is unchanged"
        + (
            f" (but q follows a written st->p that passes).\n   {m}_ERR_PARAMETER: st->p"
            f" fails its ranges; st is marked, and {api}_step returns\n"
            f"   {m}_ERR_PARAMETER with 0 V until {api}_set_parameters succeeds or a\n"
            "   reset accepts p."
            if spec.parametric
            else "."
        )
        + " */\n"
        + f"int {api}_reset({api}_state *st, const {r} pose[3], const {r} velocity[3],\n"
        + f"    const {r} ref[9]);\n\n"
        + "/* One sample: eq. (35) with the law above and the voltage limit; returns the\n"
        + "   voltages and s at this sample, then advances the integral by T_s. Before any\n"
        + f"   reset, a state from {m}_STATE_INIT steps from x = 0, which is not the\n"
        + f"   reset's state: call {api}_reset first for {spec.info.reset}. */\n"
        + _status_contract(spec)
        + f"int {api}_step({api}_state *st, const {r} pose[3], const {r} velocity[3],\n"
        + f"    const {r} ref[9], {r} voltage[{m}_N_WHEELS], {r} s[3]);\n\n"
    )
    if spec.parametric:
        text += (
            f"/* Check p (finite, ranges above) and store it with what the step divides by;\n"
            f"   {m}_ERR_PARAMETER leaves st unchanged. p may point to st->p. */\n"
            f"int {api}_set_parameters({api}_state *st, const {r} p[{m}_N_PARAMETERS]);\n\n"
        )
    return text


def header_text(spec: ApiSpec) -> str:
    """``<api>.h``: the documented public API."""
    r, m = spec.real, spec.macro
    lines = [*provenance(spec, f"{spec.api}.h"), "", *_orders(spec), "", *_numbers(spec)]
    lines += _parameter_lines(spec)
    lines += ["", *_rules(spec)]
    t_s = spec.gains.sample_time
    counts = f"#define {m}_N_WHEELS {spec.n_wheels}\n#define {m}_N_STATE {spec.n_state}\n"
    if spec.parametric:
        counts += f"#define {m}_N_PARAMETERS {len(laws.LAW_PARAMETERS)}\n"
        counts += f"#define {m}_N_DERIVED {spec.code.n_derived}\n"
    return (
        comment_block(lines)
        + f"#ifndef {m}_H\n#define {m}_H\n\n"
        + '#ifdef __cplusplus\nextern "C" {\n#endif\n\n'
        + counts
        + f"#define {m}_SAMPLE_TIME {real_literal(t_s, r)}  /* T_s = {t_s:g} s */\n"
        + f"#define {m}_VOLTAGE_LIMIT {real_literal(spec.robot.voltage_limit, r)}  /* V */\n\n"
        + _status_macros(spec)
        + _state_struct(spec)
        + _prototypes(spec)
        + "#ifdef __cplusplus\n}\n#endif\n\n"
        + f"#endif /* {m}_H */\n"
    )
