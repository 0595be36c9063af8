"""``omni-toolbox design`` end to end on the built-in robot, as the Quickstart runs it.

With no options it designs two candidates (the shaped start at the paper's bandwidth and
the fastest certified step start), simulates the chosen design and the paper's own
design, exports and verifies the C and writes the report: the README's Quickstart time.
Each run writes into a temporary folder, removed after it.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.harness import Row

_ENTRY = "import sys; from omni_toolbox.cli import main; main(sys.argv[1:])"


def _design_seconds(*options: str) -> float:
    with tempfile.TemporaryDirectory(prefix="omni-bench-design-") as scratch:
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-c", _ENTRY, "design", "--out", str(Path(scratch) / "out"), *options],
            check=True,
            capture_output=True,
        )
        return time.perf_counter() - start


def run() -> list[Row]:
    """Median of 2 runs each (a run takes tens of seconds): the chosen design, one given spec."""
    chosen = statistics.median(_design_seconds() for _ in range(2))
    given = statistics.median(_design_seconds("--omega-n", "10") for _ in range(2))
    return [
        Row("omni-toolbox design (no options)", chosen, "s", "the Quickstart's first command"),
        Row(
            "omni-toolbox design --omega-n 10",
            given,
            "s",
            f"one design, no paper runs beside it; {chosen / given:.2f}x",
        ),
    ]
