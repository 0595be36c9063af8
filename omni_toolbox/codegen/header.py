"""``<api>.h``: the documented public API of one export."""

from __future__ import annotations

import math

from omni_toolbox import laws
from omni_toolbox.codegen.spec import ApiSpec, comment_block, provenance, real_literal
from omni_toolbox.conventions import AXES, POSE, REFERENCE, VELOCITY, wheel_names

__all__ = ["header_text"]

_S_MEANING = {
    "ismc": "the integral sliding variable of eq. (49), m/s, m/s, rad/s",
    "pid": "the integral of the error, int e (eq. (36)), m s, m s, rad s",
}
_GAINS = {
    "ismc": ("kp", "kd", "rho", "phi"),
    "pid": ("kp_pid", "ki_pid", "kd_pid"),
}


def _orders(spec: ApiSpec) -> list[str]:
    degrees = ", ".join(f"{math.degrees(a):g}" for a in spec.robot.wheel_angles)
    return [
        "Units are SI; angles in rad. Array orders (omni_toolbox.conventions):",
        f"  pose[3]      = [{', '.join(POSE)}]  m, m, rad: measured world-frame P_w",
        f"  velocity[3]  = [{', '.join(VELOCITY)}]  m/s, m/s, rad/s: measured P_w'",
        f"  ref[9]       = [{', '.join(REFERENCE[:3])},",
        f"                  {', '.join(REFERENCE[3:6])},",
        f"                  {', '.join(REFERENCE[6:])}]",
        "                 = [P_des, P_des', P_des''] (eq. (29) and derivatives)",
        f"  voltage[{spec.n_wheels}]   = [{', '.join(wheel_names(spec.n_wheels))}]  V,"
        f" saturated at +-{spec.robot.voltage_limit:g} V;",
        f"                 wheel i drives along body angle d_i = {degrees} deg",
        f"  s[3]         = per axis [{', '.join(AXES)}]: {_S_MEANING[spec.kind]}",
        f"  st->x[{spec.n_state}]     = [{', '.join(laws.state_names(spec.kind))}]",
        "Signs: e = P_des - P_w (eq. (30)); U enters eq. (35) with a minus sign.",
    ]


def _numbers(spec: ApiSpec) -> list[str]:
    lines = [
        f"Sample time T_s = {spec.gains.sample_time:g} s: call *_step exactly once every T_s;",
        "the integral is advanced by forward Euler over T_s (with back-calculation",
        "anti-windup, see omni_toolbox.laws).",
        "",
        "Gains per axis (x, y, theta), SI:",
    ]
    for name in _GAINS[spec.kind]:
        values = ", ".join(f"{v:.17g}" for v in spec.gains.column(name))
        lines.append(f"  {name:<7} = [{values}]")
    if spec.gains.robot is not None and spec.gains.robot != spec.robot:
        lines += ["", "NOTE: the gains record names a different design robot than the one below."]
    lines += ["", "Nominal robot of eq. (35) (the model the law inverts):"]
    for name, value in spec.robot.to_dict().items():
        lines.append(f"  {name:<20} = {value}")
    lines.append(f"  force_gain           = {spec.robot.force_gain:.17g}  N/V")
    lines.append(f"  damping_gain         = {spec.robot.damping_gain:.17g}  N s/m")
    return lines


def _parameter_lines(spec: ApiSpec) -> list[str]:
    if not spec.parametric:
        return []
    return [
        "",
        f"st->p[{len(laws.LAW_PARAMETERS)}] holds gains and nominal model in this order",
        "(omni_toolbox.laws.LAW_PARAMETERS); initialise the state with",
        f"{spec.macro}_STATE_INIT (the values above) and change p before reset:",
        *(f"  p[{i:2d}] {name}" for i, name in enumerate(laws.LAW_PARAMETERS)),
    ]


def header_text(spec: ApiSpec) -> str:
    """``<api>.h``: the documented public API."""
    r, api, m = spec.real, spec.api, spec.macro
    lines = [*provenance(spec, f"{api}.h"), "", *_orders(spec), "", *_numbers(spec)]
    lines += _parameter_lines(spec)
    lines += [
        "",
        "Code rules: C99, no malloc, no global or static data written at run time;",
        f"reentrant: all controller memory is the plain-data {api}_state.",
        "",
        "Usage:",
        f"  {api}_state st;",
        f"  {api}_reset(&st, pose, velocity, ref);        at t = 0: s = 0 (eq. (22))",
        "  every T_s:",
        f"  {api}_step(&st, pose, velocity, ref, voltage, s);",
    ]
    fields = [f"    {r} x[{m}_N_STATE];  /* controller state, order above */"]
    defaults = ""
    init = "{ { 0 } }"
    if spec.parametric:
        fields.append(f"    {r} p[{m}_N_PARAMETERS];  /* gains and nominal model, order above */")
        values = laws.law_parameters(spec.robot, spec.gains)
        body = ", \\\n    ".join(real_literal(v, r) for v in values)
        defaults = (
            f"\n/* The design values of p. */\n"
            f"#define {m}_DEFAULT_PARAMETERS {{ \\\n    {body} }}\n"
        )
        init = f"{{ {{ 0 }}, {m}_DEFAULT_PARAMETERS }}"
    return (
        comment_block(lines)
        + f"#ifndef {m}_H\n#define {m}_H\n\n"
        + '#ifdef __cplusplus\nextern "C" {\n#endif\n\n'
        + f"#define {m}_N_WHEELS {spec.n_wheels}\n"
        + f"#define {m}_N_STATE {spec.n_state}\n"
        + (f"#define {m}_N_PARAMETERS {len(laws.LAW_PARAMETERS)}\n" if spec.parametric else "")
        + f"#define {m}_SAMPLE_TIME {real_literal(spec.gains.sample_time, r)}  /* s */\n"
        + f"#define {m}_VOLTAGE_LIMIT {real_literal(spec.robot.voltage_limit, r)}  /* V */\n\n"
        + f"typedef {r} {api}_real;\n\n"
        + "/* Plain data, no pointers: copy it, keep it in static or stack memory. */\n"
        + "typedef struct {\n"
        + "\n".join(fields)
        + f"\n}} {api}_state;\n"
        + defaults
        + f"\n/* A state with x = 0{' and p = the design values' if spec.parametric else ''}. */\n"
        + f"#define {m}_STATE_INIT {init}\n\n"
        + "/* Start (or restart) the controller at this instant: afterwards s = 0 (eq. (22)). */\n"
        + f"void {api}_reset({api}_state *st, const {r} pose[3], const {r} velocity[3],\n"
        + f"    const {r} ref[9]);\n\n"
        + "/* One sample: eq. (35) with the law above and the voltage limit; returns the\n"
        + "   voltages and s at this sample, then advances the integral by T_s. */\n"
        + f"void {api}_step({api}_state *st, const {r} pose[3], const {r} velocity[3],\n"
        + f"    const {r} ref[9], {r} voltage[{m}_N_WHEELS], {r} s[3]);\n\n"
        + "#ifdef __cplusplus\n}\n#endif\n\n"
        + f"#endif /* {m}_H */\n"
    )
