"""The second proof: a refused call writes no element of the state (Frama-C Eva).

Eva's intervals cannot state that a value equals the one it had before a call, so the
property is proven in the stronger form "the call writes no element of the state" (a
write of an equal value counts as a write), by two further Eva runs of one call each,
from any state (every bit pattern of every element: a superset of the states the call
sequences reach) and any inputs:

1. **Every write to the state is a ``st->field... = ...;`` statement.** In a copy of the
   source each such statement (:func:`state_writes`) is made ``(void) (rhs);`` and the
   state is a ``const volatile`` object (:func:`sites_driver_text`): every read of it
   gives any value of its type whatever was written before, so dropping those writes
   removes no behaviour, and any other write to it (through another pointer, a callee,
   a library function) is an invalid access Eva reports as an alarm
   (:func:`write_alarms`). Any such alarm leaves every claim unproven.
2. **Which fields a call writes.** In another copy each of those statements is marked
   with a ghost assignment ``fc_wrote |= <bit of its field>`` run just before it
   (:func:`instrument`; ghost code changes no value of the program); the driver clears
   ``fc_wrote`` before the call and asserts after it, per status, which fields the call
   may have written (:func:`flag_driver_text`, :func:`claims`). Eva keeps the states of
   each ``fc_wrote`` apart (``-eva-partition-value fc_wrote``) and each returned status
   apart (``-eva-split-return full``).

Both runs assume, as Eva does, no run-time error; the first run (:mod:`omni_toolbox.
prove.run`) proves that for every state the call sequences reach, so the claims hold
for those states: proved under the absence of run-time errors established by the first
run. The other alarms of these two runs (from states no call sequence reaches) are not
reported.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from omni_toolbox.prove.driver import ExportInfo, fill_text

__all__ = [
    "Claim",
    "claims",
    "field_bits",
    "flag_driver_text",
    "instrument",
    "sites_driver_text",
    "state_writes",
    "without_writes",
    "write_alarms",
]

# The statuses of the header (every export defines these four).
_OK, _ERR_INPUT, _ERR_NUMERIC, _ERR_PARAMETER = 0, 1, 2, 3


@dataclass(frozen=True)
class Claim:
    """One property of one exported function, as the driver asserts it."""

    function: str
    name: str
    """The ACSL assertion's name in the flag driver (``<function>_unchanged``...)."""
    text: str
    """What it states, for the report."""


def field_bits(info: ExportInfo) -> dict[str, int]:
    """One bit per field of the state struct, in declaration order (``{"q": 1, ...}``)."""
    names: list[str] = []
    for lvalue in info.state_fields:
        name = lvalue.split("[")[0]
        if name not in names:
            names.append(name)
    return {name: 1 << k for k, name in enumerate(names)}


def sites_driver_text(info: ExportInfo) -> str:
    """Run 1's driver: each exported function once, on a ``const volatile`` state."""
    api, macro, real = info.api, info.macro, info.real
    calls = [
        f"    case 0: {api}_reset(fc_st, pose, velocity, ref); break;",
        f"    case 1: {api}_step(fc_st, pose, velocity, ref, voltage, s); break;",
    ]
    if info.parameters:
        calls.append(
            f"    case 2: fc_any(p, {macro}_N_PARAMETERS); {api}_set_parameters(fc_st, p); break;"
        )
    p_decl = f"  {real} p[{macro}_N_PARAMETERS];\n" if info.parameters else ""
    return (
        "/* Frama-C driver written by omni_toolbox.prove: every write to the state an alarm. */\n"
        f'#include "{info.header.name}"\n'
        '#include "__fc_builtin.h"\n\n'
        + fill_text(real)
        + "\n/* Every read any value of its type; every write an invalid access (an alarm). */\n"
        f"static const volatile {api}_state fc_state;\n\n"
        "int main(void) {\n"
        f"  {api}_state *fc_st = ({api}_state *) &fc_state;\n"
        f"  {real} pose[3], velocity[3], ref[9], voltage[{macro}_N_WHEELS], s[3];\n"
        + p_decl
        + "  fc_any(pose, 3);\n"
        "  fc_any(velocity, 3);\n"
        "  fc_any(ref, 9);\n"
        f"  switch (Frama_C_interval(0, {len(calls) - 1})) {{\n" + "\n".join(calls) + "\n"
        "  default: break;\n"
        "  }\n"
        "  return 0;\n"
        "}\n"
    )


_WRITE = re.compile(
    r"\bst->(?P<field>[A-Za-z_]\w*)(?:\[[^\]]*\])*\s*(?:[-+*/%&|^]|<<|>>)?=(?!=)"
    r"(?P<rhs>[^;]*);"
)
"""A statement that writes an element of the state: ``st->field[...] (op)= rhs;``."""


def state_writes(text: str) -> tuple[tuple[int, str], ...]:
    """``(line, field)`` of every ``st->field... = ...;`` statement of the source."""
    return tuple(
        (text.count("\n", 0, m.start()) + 1, m.group("field")) for m in _WRITE.finditer(text)
    )


def without_writes(text: str) -> str:
    """Run 1's source: every :func:`state_writes` statement ``st->f = rhs;`` made
    ``(void) (rhs);`` (same lines). The state is read-only there, and its reads give any
    value whatever was written, so dropping these writes removes no behaviour; every other
    write to the state is left to raise Eva's alarm."""
    return _WRITE.sub(lambda m: f"(void) ({m.group('rhs')});", text)


def write_alarms(rows: list[dict[str, str]]) -> tuple[str, ...]:
    """Run 1's alarms of a write Eva could not prove valid (``\\valid(...)``, as a
    memory access or a library function's precondition), as ``line: property``: each
    may be a write to the state that no :func:`state_writes` statement makes."""
    found = []
    for row in rows:
        prop = row.get("property", "")
        kind = row.get("property kind", "")
        if row.get("status") in _VALID:
            continue
        if (kind == "mem_access" or kind.startswith("precondition")) and "\\valid(" in prop:
            found.append(f"{row.get('file')}:{row.get('line')}: {prop}")
    return tuple(sorted(set(found)))


def instrument(text: str, bits: dict[str, int]) -> str:
    """Run 2's source: each :func:`state_writes` statement ``S`` made ``{ /*@ ghost
    fc_wrote |= bit of its field; */ S }`` (same lines), ``fc_wrote`` declared on line 1."""

    def mark(m: re.Match[str]) -> str:
        return f"{{ /*@ ghost fc_wrote |= {bits[m.group('field')]}; */ {m.group(0)} }}"

    return "/*@ ghost int fc_wrote; */ " + _WRITE.sub(mark, text)


_VALID = {"Valid", "Valid under hyp.", "Valid but dead", "Dead"}


def claims(info: ExportInfo) -> tuple[Claim, ...]:
    """The properties the flag driver asserts, per exported function."""
    api = info.api
    everything = "no element of the state written"
    out = [Claim(f"{api}_step", "step_unchanged", f"nonzero status: {everything}")]
    if not info.parameters:
        out.append(Claim(f"{api}_reset", "reset_unchanged", f"nonzero status: {everything}"))
        return tuple(out)
    bits = field_bits(info)
    dynamic = [name for name in bits if name not in {"p", "q", "ready"}]
    out += [
        Claim(
            f"{api}_set_parameters",
            "set_parameters_unchanged",
            f"nonzero status: {everything}",
        ),
        Claim(
            f"{api}_reset",
            "reset_marked",
            "ERR_PARAMETER: no element written but ready, which is 0 (the header's mark)",
        ),
        Claim(
            f"{api}_reset",
            "reset_input",
            f"ERR_INPUT/ERR_NUMERIC: {', '.join(dynamic)} not written, ready 1 (p, q: no"
            " claim; reset first stores st->p and its q by set_parameters)",
        ),
    ]
    return tuple(out)


def flag_driver_text(info: ExportInfo) -> str:
    """Run 2's driver (appended to the :func:`instrument` source, one translation unit):
    each exported function once from any state, the written fields asserted per status."""
    api, macro, real = info.api, info.macro, info.real
    bits = field_bits(info)
    by_name = {c.name: c for c in claims(info)}

    def check(name: str, condition: str, predicate: str) -> str:
        assert name in by_name
        return f"      if ({condition}) {{ /*@ assert {name}: {predicate}; */ }}"

    calls = [
        "    case 0:",
        f"      status = {api}_reset(&st, pose, velocity, ref);",
    ]
    if info.parameters:
        others = sum(b for n, b in bits.items() if n != "ready")
        dynamic = sum(b for n, b in bits.items() if n not in {"p", "q", "ready"})
        calls += [
            check(
                "reset_marked",
                f"status == {_ERR_PARAMETER}",
                f"(fc_wrote & {others}) == 0 && st.ready == 0",
            ),
            check(
                "reset_input",
                f"status == {_ERR_INPUT} || status == {_ERR_NUMERIC}",
                f"(fc_wrote & {dynamic}) == 0 && st.ready == 1",
            ),
        ]
    else:
        calls.append(check("reset_unchanged", f"status != {_OK}", "fc_wrote == 0"))
    calls += [
        "      break;",
        "    case 1:",
        f"      status = {api}_step(&st, pose, velocity, ref, voltage, s);",
        check("step_unchanged", f"status != {_OK}", "fc_wrote == 0"),
        "      break;",
    ]
    if info.parameters:
        calls += [
            "    case 2:",
            f"      fc_any(p, {macro}_N_PARAMETERS);",
            f"      status = {api}_set_parameters(&st, p);",
            check("set_parameters_unchanged", f"status != {_OK}", "fc_wrote == 0"),
            "      break;",
        ]
    cases = 3 if info.parameters else 2
    p_decl = f"  {real} p[{macro}_N_PARAMETERS];\n" if info.parameters else ""
    return (
        "\n/* Frama-C driver written by omni_toolbox.prove: the fields a refused call writes. */\n"
        '#include "__fc_builtin.h"\n\n' + fill_text(real) + "\nint main(void) {\n"
        f"  {api}_state st;\n"
        f"  {real} pose[3], velocity[3], ref[9], voltage[{macro}_N_WHEELS], s[3];\n"
        + p_decl
        + "  int status;\n"
        "  Frama_C_make_unknown((char *) &st, sizeof st);  /* any state */\n"
        "  fc_any(pose, 3);\n"
        "  fc_any(velocity, 3);\n"
        "  fc_any(ref, 9);\n"
        "  /*@ ghost fc_wrote = 0; */\n"
        f"  switch (Frama_C_interval(0, {cases - 1})) {{\n" + "\n".join(calls) + "\n"
        "    default: break;\n"
        "  }\n"
        "  return 0;\n"
        "}\n"
    )
