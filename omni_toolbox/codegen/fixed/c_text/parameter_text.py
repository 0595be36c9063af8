"""The C text of run-time parameters in a fixed-point export (``--parameters vector``).

``st->p`` holds the gains and nominal model (order :data:`omni_toolbox.laws.LAW_PARAMETERS`),
each an ``int32`` in its own Q format; ``st->q`` what the step would divide by.
``<api>_set_parameters`` (and ``<api>_reset``, from ``st->p``) checks every element the law
reads against its declared range (:class:`~.parameters.ParameterBox`) and ``T_s rho < Phi``
(:func:`~.parameters.layer_rules`), then computes ``q`` with the lowered setup in integers
(divisions and square roots there only). ``set_parameters`` refusing ``p`` leaves the state
unchanged; ``reset`` refusing a written ``st->p`` marks the state (``st->ready = 0``), and the
step returns ``<MACRO>_ERR_PARAMETER`` until one of them succeeds.
"""

from __future__ import annotations

import numpy as np

from omni_toolbox import laws
from omni_toolbox.codegen.fixed.c_text.emit import program_body
from omni_toolbox.codegen.fixed.c_text.helpers import RUNTIME_HELPERS
from omni_toolbox.codegen.fixed.lowering.law import FixedLaw
from omni_toolbox.codegen.fixed.lowering.parameters import ParameterBox, layer_rules
from omni_toolbox.codegen.spec import PARAMETER_UNITS

__all__ = [
    "default_vectors",
    "derive_text",
    "helpers_text",
    "parameter_comment",
    "parameter_macros",
]


def _box(law: FixedLaw) -> ParameterBox:
    if law.parameters is None:
        raise ValueError("this fixed-point law has no run-time parameters")
    return law.parameters


def default_vectors(law: FixedLaw) -> tuple[np.ndarray, np.ndarray]:
    """``(p, q)``: the integers of the design values and of their setup (bit-accurate)."""
    box = _box(law)
    p = box.to_int(np.asarray(box.values))
    status, q = law.evaluate_setup(p)
    if status[0] != 0:
        raise ValueError("the design values fail set_parameters' checks")
    return p[0], q[0]


def parameter_comment(law: FixedLaw, api: str) -> list[str]:
    """Header comment lines: the layout, formats, ranges and rules of ``st->p``."""
    box = _box(law)
    macro = api.upper()
    lines = [
        "Run-time parameters: st->p[N_PARAMETERS] holds gains and nominal model in the order",
        "of omni_toolbox.laws.LAW_PARAMETERS, each an int32 in the Q format below;",
        f"{macro}_STATE_INIT holds the design values. Change p only through",
        f"{api}_set_parameters (or write st->p, then call {api}_reset): both",
        "check every element the law reads against the range it was analysed for and",
        "T_s rho < Phi (the boundary layer's rule with one sample of delay), and compute",
        "st->q, what the step would otherwise divide by. set_parameters refuses a p",
        "outside with ERR_PARAMETER and leaves the state unchanged; reset refuses a written",
        "st->p with ERR_PARAMETER and marks the state, so that every step then returns",
        "ERR_PARAMETER (0 V) until set_parameters succeeds or a reset accepts p. A p",
        "written without either is not checked. Ranges (SI), formats:",
    ]
    for line, frac, name in zip(box.lines(), box.fracs, laws.LAW_PARAMETERS, strict=True):
        unit = PARAMETER_UNITS.get(name, "")
        fmt = "" if "unused" in line else f"  Q{frac}"
        lines.append(f"{line}{fmt} {unit}".rstrip())
    if layer_rules(law.kind, box):
        lines.append("and per axis T_s rho < Phi.")
    sample_time = laws.LAW_PARAMETERS.index("sample_time")
    value = box.limits()[sample_time][0]
    lines += [
        f"p[sample_time] must be {macro}_P_SAMPLE_TIME_VALUE ({value}): {macro}_TO_FIXED of the",
        "double constant gives it, of a float not (24 bits are too few for its format).",
        f"The ends of each range above convert with {macro}_TO_FIXED to accepted integers.",
    ]
    return lines


def parameter_macros(law: FixedLaw, macro: str) -> str:
    """Index and format macros of ``p``, the sizes, and the default ``p`` and ``q``."""
    box = _box(law)
    p, q = default_vectors(law)
    lines = [
        f"#define {macro}_N_PARAMETERS {len(laws.LAW_PARAMETERS)}",
        f"#define {macro}_N_DERIVED {law.n_derived}",
        f"/* p[index] and its format: p[{macro}_P_MASS] = {macro}_TO_FIXED(6.0,"
        f" {macro}_P_MASS_FRAC). */",
    ]
    for i, (name, frac) in enumerate(zip(laws.LAW_PARAMETERS, box.fracs, strict=True)):
        lines.append(f"#define {macro}_P_{name.upper()} {i}")
        lines.append(f"#define {macro}_P_{name.upper()}_FRAC {frac}")
    sample_time = laws.LAW_PARAMETERS.index("sample_time")
    lines.append(f"#define {macro}_P_SAMPLE_TIME_VALUE {int(p[sample_time])}")
    body = ", \\\n    ".join(str(int(v)) for v in p)
    derived = ", \\\n    ".join(str(int(v)) for v in q)
    lines += [
        "/* The design values of p, and q = setup(p). */",
        f"#define {macro}_DEFAULT_PARAMETERS {{ \\\n    {body} }}",
        f"#define {macro}_DEFAULT_DERIVED {{ \\\n    {derived} }}",
    ]
    return "\n".join(lines) + "\n"


def helpers_text(law: FixedLaw) -> str:
    """The C helpers the setup needs: ``fx_div`` if it divides, ``fx_isqrt`` for a root."""
    ops = {n.op for n in law.setup.nodes} if law.setup is not None else set()
    return "".join(text for op, text in RUNTIME_HELPERS.items() if op in ops)


def derive_text(law: FixedLaw, api: str) -> str:
    """``<api>_derive`` (static: check ``p``, compute ``q``) and ``<api>_set_parameters``."""
    box = _box(law)
    if law.setup is None:
        raise ValueError("this fixed-point law has no setup")
    m = api.upper()
    refuse = f"return {m}_ERR_PARAMETER;"
    checks = []
    for i, (lo, hi) in sorted(box.limits().items()):
        name = laws.LAW_PARAMETERS[i]
        if lo == hi:
            checks.append(f"  if (p[{i}] != {lo}) {refuse}  /* {name}, baked in */")
        else:
            checks.append(f"  if (p[{i}] < {lo} || p[{i}] > {hi}) {refuse}  /* {name} */")
    for rule in layer_rules(law.kind, box):
        checks.append(
            f"  if (!((int64_t) p[{rule.rho}] * {rule.k} < (int64_t) p[{rule.phi}]"
            f" * INT64_C({1 << rule.shift}))) {refuse}  /* T_s rho < Phi */"
        )
    store = [f"  q[{j}] = {{q{j}}};" for j in range(law.n_derived)]
    setup = program_body(
        law.setup,
        outputs=("q",),
        source={"p": "p[{}]"},
        status_input=f"{m}_ERR_PARAMETER",
        zero=[],
        store=store,
    )
    return (
        helpers_text(law)
        + "\n/* Check p (ranges of the header, T_s rho < Phi) and compute q = setup(p). */\n"
        + f"static int {api}_derive(const int32_t p[{m}_N_PARAMETERS],"
        + f" int32_t q[{m}_N_DERIVED]) {{\n"
        + "\n".join(checks)
        + "\n"
        + setup
        + f"  return {m}_OK;\n}}\n\n"
        + f"int {api}_set_parameters({api}_state *st, const int32_t p[{m}_N_PARAMETERS]) {{\n"
        + f"  int32_t q[{m}_N_DERIVED];\n"
        + "  int i;\n"
        + f"  const int status = {api}_derive(p, q);\n"
        + f"  if (status != {m}_OK) return status;\n"
        + f"  for (i = 0; i < {m}_N_PARAMETERS; ++i) st->p[i] = p[i];\n"
        + f"  for (i = 0; i < {m}_N_DERIVED; ++i) st->q[i] = q[i];\n"
        + "  st->ready = 1;\n"
        + f"  return {m}_OK;\n}}\n"
    )
