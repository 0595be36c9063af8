"""One argument reduction for the sine and cosine of the same angle (a measurement aid).

CasADi prints ``cos(t)`` and ``sin(t)`` of the heading as two libm calls, and
newlib's ``sinf``/``cosf`` each reduce the argument (``__ieee754_rem_pio2f``); GCC
does not merge them for ``arm-none-eabi`` (newlib's ``sincosf`` is a wrapper that
calls both). :func:`share_trig_reduction` rewrites an exported float source so the
pair becomes one ``pil_sincosf`` (``data/sincosf.h``), which is what a generator
change would emit; the PIL build with ``shared_trig=True`` measures its effect.
"""

from __future__ import annotations

import re

from omni_toolbox.exceptions import ToolchainError

__all__ = ["share_trig_reduction"]

_COS = re.compile(r"^([ \t]*)(a\d+)=cosf\((a\d+)\);$", re.MULTILINE)


def share_trig_reduction(source: str) -> str:
    """``source`` with each ``c=cosf(t); ... s=sinf(t);`` pair computed by one call.

    The pair qualifies when ``t`` is not assigned between the two lines; the sine
    goes to a fresh local (CasADi reuses its work variables, so ``s`` may still be
    live in between) that is copied to ``s`` where the ``sinf`` was.

    Raises
    ------
    ToolchainError
        If the source holds no such pair (nothing to measure).
    """
    text = source
    pairs = 0
    for match in reversed(list(_COS.finditer(source))):
        indent, cosine, angle = match.groups()
        rest = text[match.end() :]
        sine = re.search(rf"^([ \t]*)(a\d+)=sinf\({angle}\);$", rest, re.MULTILINE)
        if sine is None or re.search(rf"^[ \t]*{angle}=", rest[: sine.start()], re.MULTILINE):
            continue
        local = f"pil_sin_{angle}"
        after = (
            rest[: sine.start()] + f"{sine.group(1)}{sine.group(2)}={local};" + rest[sine.end() :]
        )
        call = f"{indent}casadi_real {local};\n{indent}pil_sincosf({angle}, &{local}, &{cosine});"
        text = text[: match.start()] + call + after
        pairs += 1
    if pairs == 0:
        raise ToolchainError("no cosf/sinf pair of the same angle in the export to share")
    return '#include "sincosf.h"\n' + text
