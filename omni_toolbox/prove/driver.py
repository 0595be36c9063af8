"""The Frama-C driver of an exported folder: the header's contract as a ``main``.

:func:`describe` reads what a driver needs from an export's header (the API stem, the
C type of the inputs, the wheel and parameter counts, whether ``set_parameters`` exists,
the voltage limit) and :func:`driver_text` writes a ``main`` that, in a loop taken any
number of times, gives every input any value of its C type (``Frama_C_int_interval``
over all of ``int32_t``; for ``float`` and ``double`` ``Frama_C_make_unknown``, any bit
pattern: NaN and both infinities included) and makes any call the header allows:
``reset``, ``step``, ``set_parameters`` with any vector, or any ``st.p`` written and
then ``reset`` (the header's two ways to change ``p``). After every call the driver
asserts the status contract in ACSL (Eva evaluates each assertion and reports it as
proven or as an alarm):

* a nonzero status of ``step``: every voltage and ``s`` is 0;
* status 0 of ``step``: every voltage finite (``float``/``double``) and within the
  voltage limit (baked: the header's; ``--parameters vector``: the largest limit
  ``set_parameters`` accepts, the bound every accepted vector obeys).

The state starts as ``<PREFIX>_STATE_INIT``, the header's one way to make a state.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from omni_toolbox.exceptions import InputFileError

__all__ = ["ExportInfo", "describe", "driver_text", "fill_text"]

_REAL_TYPES = ("int32_t", "float", "double")


@dataclass(frozen=True)
class ExportInfo:
    """What the driver needs of one export (read from its header by :func:`describe`)."""

    directory: Path
    header: Path
    source: Path
    api: str
    """The stem of the C names, e.g. ``omni_ismc``."""
    real: str
    """``int32_t`` (``--real fixed``), ``float`` or ``double``."""
    wheels: int
    parameters: int
    """``N_PARAMETERS`` (0 when the export bakes its parameters in)."""
    voltage_limit: str
    """The bound of ``|voltage[i]|`` on status 0, as a C constant of the export's type."""
    state_fields: tuple[str, ...]
    """Every scalar of the state, as C lvalues relative to it (``acc[0]``, ``ready``)."""
    state_bounds: tuple[int, ...]
    """The saturation bounds of the state's integral accumulators (fixed point), for
    Eva's widening: the values the accumulators are clamped to."""
    contracted: tuple[str, ...] = ()
    """The source's functions declared with an ACSL contract before their body (the
    float exports' clips ``casadi_fmax``/``casadi_fmin``): Eva uses the contract, WP
    proves it."""

    @property
    def macro(self) -> str:
        """The upper-case macro prefix (``OMNI_ISMC``)."""
        return self.api.upper()

    @property
    def fixed(self) -> bool:
        """``True`` for the integer-only export."""
        return self.real == "int32_t"


def describe(directory: Path) -> ExportInfo:
    """The :class:`ExportInfo` of the export in ``directory``.

    Raises
    ------
    InputFileError
        If the folder holds no exported header and source, or the header is not one
        ``omni-toolbox export`` writes.
    """
    directory = Path(directory)
    headers = sorted(
        h
        for h in directory.glob("*.h")
        if re.search(r"\bint \w+_step\(", h.read_text(encoding="utf-8", errors="replace"))
    )
    if len(headers) != 1:
        raise InputFileError(
            f"{directory}: expected one exported header (<prefix>_<controller>.h with a"
            f" *_step function), found {len(headers)}"
        )
    header = headers[0]
    source = header.with_suffix(".c")
    if not source.is_file():
        raise InputFileError(f"{directory}: {header.name} has no {source.name} beside it")
    text = header.read_text(encoding="utf-8")
    step = re.search(r"\bint (\w+)_step\(\w+ \*st, const (\w+) pose\[3\]", text)
    if step is None or step.group(2) not in _REAL_TYPES:
        raise InputFileError(f"{header}: no step prototype of an omni-toolbox export")
    api, real = step.group(1), step.group(2)
    macro = api.upper()

    def number(name: str, default: int | None = None) -> int:
        found = re.search(rf"#define {macro}_{name} (\d+)", text)
        if found is None:
            if default is None:
                raise InputFileError(f"{header}: no {macro}_{name}")
            return default
        return int(found.group(1))

    wheels = number("N_WHEELS")
    parameters = number("N_PARAMETERS", 0) if f"{api}_set_parameters(" in text else 0
    code = source.read_text(encoding="utf-8")
    fields = _state_fields(header, text, api)
    return ExportInfo(
        directory=directory,
        header=header,
        source=source,
        api=api,
        real=real,
        wheels=wheels,
        parameters=parameters,
        voltage_limit=_voltage_limit(header, text, macro, real, parameters),
        state_fields=fields,
        state_bounds=tuple(sorted({int(v) for v in re.findall(r"> INT64_C\((\d+)\)\) n", code)})),
        # An ACSL contract on a prototype (the body follows later): /*@ ... */ static ...;
        contracted=tuple(re.findall(r"/\*@[^@]*?\*/\nstatic \w+ (\w+)\([^)]*\);\n", code)),
    )


def _state_fields(header: Path, text: str, api: str) -> tuple[str, ...]:
    body = re.search(r"typedef struct \{(.*?)\} " + api + r"_state;", text, re.S)
    if body is None:
        raise InputFileError(f"{header}: no {api}_state")
    macros = {m: int(v) for m, v in re.findall(r"#define (\w+) (\d+)\b", text)}
    fields: list[str] = []
    for name, size in re.findall(r"^\s*\w+ (\w+)(?:\[(\w+)\])?;", body.group(1), re.M):
        if not size:
            fields.append(name)
            continue
        count = int(size) if size.isdigit() else macros.get(size)
        if count is None:
            raise InputFileError(f"{header}: unknown size {size} of {api}_state.{name}")
        fields += [f"{name}[{k}]" for k in range(count)]
    return tuple(fields)


def _voltage_limit(header: Path, text: str, macro: str, real: str, parameters: int) -> str:
    if real == "int32_t":
        frac = re.search(rf"#define {macro}_VOLTAGE_FRAC (\d+)", text)
        if frac is None:
            raise InputFileError(f"{header}: no {macro}_VOLTAGE_FRAC")
        if parameters:
            found = re.search(r"voltage_limit\s+in \[[^,]+, ([0-9.eE+-]+)\]", text)
        else:
            found = re.search(r"saturated at \+-([0-9.eE+-]+) V", text)
        if found is None:
            raise InputFileError(f"{header}: no voltage limit in the header comment")
        return str(round(float(found.group(1)) * 2 ** int(frac.group(1))))
    if parameters:
        # Any accepted limit is at most sqrt(FLT_MAX) (sqrt(DBL_MAX) in double): the
        # header's range of a used value.
        return "1.8446742974197924e19f" if real == "float" else "1.3407807929942596e154"
    found = re.search(rf"#define {macro}_VOLTAGE_LIMIT (\S+)", text)
    if found is None:
        raise InputFileError(f"{header}: no {macro}_VOLTAGE_LIMIT")
    return found.group(1)


def fill_text(real: str) -> str:
    """``fc_any``: the driver helper that gives ``v[0 .. n-1]`` any bit pattern."""
    what = "every int32_t" if real == "int32_t" else "every finite value, +-0, +-Inf and NaN"
    return (
        f"/* v[0 .. n-1]: any bit pattern ({what}). */\n"
        f"static void fc_any({real} *v, int n) {{\n"
        f"  Frama_C_make_unknown((char *) v, (size_t) n * sizeof ({real}));\n"
        "}\n"
    )


def driver_text(info: ExportInfo) -> str:
    """The C of the driver's ``main`` for ``info`` (module docstring)."""
    api, macro, real, n = info.api, info.macro, info.real, info.wheels
    zero = " && ".join(f"voltage[{i}] == 0" for i in range(n))
    zero_s = " && ".join(f"s[{i}] == 0" for i in range(3))
    limit = info.voltage_limit
    bounded = " && ".join(f"-{limit} <= voltage[{i}] <= {limit}" for i in range(n))
    finite = "" if info.fixed else " && ".join(f"\\is_finite(voltage[{i}])" for i in range(n))
    ok = f"{finite} && {bounded}" if finite else bounded
    bounds = ", ".join(f"{b}, -{b}" for b in info.state_bounds)
    clauses = " ".join(f"loop widen_hints st.acc[{k}], {bounds};" for k in range(3))
    hints = f"  /*@ {clauses} */\n" if bounds else ""
    # With run-time parameters the analysis keeps the states of a refused p (ready 0) apart
    # from those of an accepted one (run.py partitions on fc_ready, set after each call):
    # joined, its intervals would give the accepted state the refused p's values.
    mark = " fc_ready = st.ready;" if info.parameters else ""
    calls = [
        f"    case 0: {api}_reset(&st, pose, velocity, ref);{mark} break;",
        "    case 1:",
        f"      status = {api}_step(&st, pose, velocity, ref, voltage, s);",
        "      if (status != 0) {",
        f"        /*@ assert step_refused: {zero} && {zero_s}; */",
        "      } else {",
        f"        /*@ assert step_ok: {ok}; */",
        "      }",
        "      break;",
    ]
    cases = 2
    if info.parameters:
        calls += [
            "    case 2:",
            f"      fc_any(p, {macro}_N_PARAMETERS);",
            f"      {api}_set_parameters(&st, p);{mark}",
            "      break;",
            "    case 3:  /* the header's other way: write st.p, then reset */",
            f"      fc_any(st.p, {macro}_N_PARAMETERS);",
            f"      {api}_reset(&st, pose, velocity, ref);{mark}",
            "      break;",
        ]
        cases = 4
    p_decl = f"  {real} p[{macro}_N_PARAMETERS];\n" if info.parameters else ""
    return (
        "/* Frama-C driver written by omni_toolbox.prove: the header's contract. */\n"
        f'#include "{info.header.name}"\n'
        '#include "__fc_builtin.h"\n\n'
        + fill_text(real)
        + (
            "\nint fc_ready;  /* st.ready after the last call (Eva partitions on it) */\n"
            if info.parameters
            else ""
        )
        + "\nint main(void) {\n"
        f"  {api}_state st = {macro}_STATE_INIT;\n"
        f"  {real} pose[3], velocity[3], ref[9], voltage[{macro}_N_WHEELS], s[3];\n"
        + p_decl
        + "  int status;\n"
        + ("  fc_ready = st.ready;\n" if info.parameters else "")
        + hints
        + "  while (Frama_C_nondet(0, 1)) {\n"
        "    fc_any(pose, 3);\n"
        "    fc_any(velocity, 3);\n"
        "    fc_any(ref, 9);\n"
        f"    switch (Frama_C_interval(0, {cases - 1})) {{\n" + "\n".join(calls) + "\n"
        "    default: break;\n"
        "    }\n"
        "  }\n"
        "  return 0;\n"
        "}\n"
    )
