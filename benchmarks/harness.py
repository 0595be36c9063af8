"""A tiny benchmark harness: medians of repeated runs, printed as one table.

Each ``benchmarks/bench_*.py`` module defines ``run() -> list[Row]``.
``python -m benchmarks`` imports every such module, runs it and prints one
table; ``python -m benchmarks simulate`` runs only ``bench_simulate.py``.
Timings are medians over repeats measured in the same process, so ratios
between rows of one run are meaningful even on a noisy machine.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Row", "median_seconds"]


@dataclass(frozen=True, slots=True)
class Row:
    """One line of the table: a case, its measured value, its unit, and a note (target, ratio)."""

    case: str
    value: float
    unit: str
    note: str = ""


def median_seconds(function: Callable[[], object], *, repeat: int = 7, warmup: int = 1) -> float:
    """Median wall time of ``function()`` over ``repeat`` runs after ``warmup`` runs, s."""
    for _ in range(warmup):
        function()
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)
