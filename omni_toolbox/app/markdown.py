"""Markdown cells and tables for ``report.md`` (:mod:`omni_toolbox.app.report`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

__all__ = ["fmt", "table"]


def fmt(value: Any) -> str:
    """A cell: numbers to 4 significant digits, lists joined, None (a JSON inf margin) as inf."""
    if value is None:
        return "inf"
    if isinstance(value, list | tuple):
        return ", ".join(fmt(v) for v in value)
    if isinstance(value, float):
        return "inf" if math.isinf(value) else f"{value:.4g}"
    return str(value)


def table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    """A Markdown table, cells by :func:`fmt`, and a blank line."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(cell) for cell in row) + " |" for row in rows]
    return [*lines, ""]
