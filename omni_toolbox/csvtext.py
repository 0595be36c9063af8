"""The number rule of the CSV files the toolbox reads (waypoints, identification logs).

A field holds a **plain decimal number**: an optional sign, digits with at most one
decimal point, an optional exponent (``0.25``, ``-3``, ``.5``, ``1e-3``), and its
value is finite. Python's ``float`` accepts more, and each of these is refused:
digit separators (``1_000``), ``inf``, ``nan``, ``infinity``, hexadecimal, other
scripts' digits, and a decimal that overflows (``1e999``). The readers name the
file, line and column of a refused field in their own error
(:class:`~omni_toolbox.exceptions.InputFileError` for waypoints,
:class:`~omni_toolbox.exceptions.LogError` for logs); this module only decides.

A core module (standard library only): the trajectories (core) and the
identification (runtime) both read it.
"""

from __future__ import annotations

import math
import re
from typing import Literal

__all__ = ["DECIMAL", "Fault", "decimal_fault"]

DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
"""A plain decimal number (use ``fullmatch``); ASCII digits only."""

Fault = Literal["separator", "syntax", "infinite"]
"""Why a field is refused: a digit separator ``_``, not the decimal syntax otherwise,
or a decimal whose value overflows to infinity."""


def decimal_fault(text: str) -> Fault | None:
    """Why ``text`` (already stripped) is not a finite plain decimal number; None if it is.

    Examples
    --------
    >>> decimal_fault("1e-3") is None
    True
    >>> decimal_fault("1_000"), decimal_fault("nan"), decimal_fault("1e999")
    ('separator', 'syntax', 'infinite')
    """
    if DECIMAL.fullmatch(text) is None:
        return "separator" if "_" in text else "syntax"
    return None if math.isfinite(float(text)) else "infinite"
