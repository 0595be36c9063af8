"""``python -m benchmarks [NAME ...]``: run the benchmarks and print one table."""

from __future__ import annotations

import importlib
import pkgutil
import sys
from pathlib import Path

from benchmarks.harness import Row


def _modules(selected: list[str]) -> list[str]:
    here = Path(__file__).parent
    names = sorted(m.name for m in pkgutil.iter_modules([str(here)]) if m.name.startswith("bench_"))
    if selected:
        names = [n for n in names if n.removeprefix("bench_") in selected or n in selected]
    return names


def main(argv: list[str]) -> int:
    rows: list[tuple[str, Row]] = []
    for name in _modules(argv):
        module = importlib.import_module(f"benchmarks.{name}")
        print(f"running {name} ...", file=sys.stderr, flush=True)
        rows.extend((name.removeprefix("bench_"), row) for row in module.run())
    width = max([len(row.case) for _, row in rows] + [4])
    print(f"{'group':<12} {'case':<{width}} {'value':>12} {'unit':<8} note")
    print("-" * (width + 40))
    for group, row in rows:
        print(f"{group:<12} {row.case:<{width}} {row.value:>12.4g} {row.unit:<8} {row.note}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
