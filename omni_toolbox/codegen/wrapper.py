"""``<api>.c``: CasADi's generated law and the stateful C API wrapper around it."""

from __future__ import annotations

from omni_toolbox.codegen.spec import ApiSpec, comment_block, provenance

__all__ = ["source_text"]


def source_text(spec: ApiSpec) -> str:
    """``<api>.c``: CasADi's generated code and the stateful wrapper around it."""
    code, api, r, m = spec.code, spec.api, spec.real, spec.macro
    sz_arg, sz_res, sz_iw, sz_w = code.work
    lines = [
        *provenance(spec, f"{api}.c"),
        "",
        "The section between the CasADi markers is casadi.CodeGenerator output for the",
        f"functions {code.law_name} (the law) and {code.init_name} (the reset), post-processed",
        "by omni_toolbox.codegen.generate (unused-parameter casts, fmin/fmax as",
        "comparisons" + (", single-precision literals and math calls)." if r == "float" else ")."),
        "Work array sizes are those CasADi's *_work functions report at generation time.",
    ]
    p_arg = "  arg[4] = st->p;\n" if spec.parametric else ""
    p_init = "  arg[3] = st->p;\n" if spec.parametric else ""
    return (
        comment_block(lines)
        + f'#include "{api}.h"\n\n'
        + f"#define casadi_real {r}\n#define casadi_int int\n\n"
        + f"/* ---- begin CasADi {spec.casadi_version} generated code ---- */\n"
        + code.source
        + "/* ---- end CasADi generated code ---- */\n\n"
        + f"#define {m}_SZ_ARG {max(sz_arg, 1)}\n#define {m}_SZ_RES {max(sz_res, 1)}\n"
        + f"#define {m}_SZ_IW {max(sz_iw, 1)}\n#define {m}_SZ_W {max(sz_w, 1)}\n\n"
        + f"void {api}_reset({api}_state *st, const {r} pose[3], const {r} velocity[3],\n"
        + f"    const {r} ref[9]) {{\n"
        + f"  const casadi_real *arg[{m}_SZ_ARG] = {{ 0 }};\n"
        + f"  casadi_real *res[{m}_SZ_RES] = {{ 0 }};\n"
        + f"  casadi_int iw[{m}_SZ_IW];\n  casadi_real w[{m}_SZ_W];\n"
        + "  arg[0] = pose;\n  arg[1] = velocity;\n  arg[2] = ref;\n"
        + p_init
        + "  res[0] = st->x;\n"
        + f"  (void) {code.init_name}(arg, res, iw, w, 0);\n}}\n\n"
        + f"void {api}_step({api}_state *st, const {r} pose[3], const {r} velocity[3],\n"
        + f"    const {r} ref[9], {r} voltage[{m}_N_WHEELS], {r} s[3]) {{\n"
        + f"  const casadi_real *arg[{m}_SZ_ARG] = {{ 0 }};\n"
        + f"  casadi_real *res[{m}_SZ_RES] = {{ 0 }};\n"
        + f"  casadi_int iw[{m}_SZ_IW];\n  casadi_real w[{m}_SZ_W];\n"
        + f"  casadi_real x_next[{m}_N_STATE];\n  int i;\n"
        + "  arg[0] = st->x;\n  arg[1] = pose;\n  arg[2] = velocity;\n  arg[3] = ref;\n"
        + p_arg
        + "  res[0] = voltage;\n  res[1] = s;\n  res[2] = x_next;\n"
        + f"  (void) {code.law_name}(arg, res, iw, w, 0);\n"
        + "  /* x_next is separate because CasADi may write outputs before reading all inputs. */\n"
        + f"  for (i = 0; i < {m}_N_STATE; ++i) st->x[i] = x_next[i];\n}}\n"
    )
