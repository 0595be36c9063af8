"""``python -m benchmarks.compare REV NAME ...``: the benchmarks of ``REV`` and of this tree.

A change's cost is a ratio measured in one run: both trees' benchmarks run in the same
session, alternating (``base, new, base, new, ...``, ``--rounds`` times) so that a load
that comes and goes falls on both. Each tree runs in its own process with its own
checkout on ``PYTHONPATH``; ``REV`` is checked out into a temporary git worktree,
removed at the end. The table gives, per row, the median over the rounds of each tree
and their ratio ``new / base`` (for times, above 1 is slower).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

_RUNNER = """
import json, sys
import importlib
rows = []
for name in sys.argv[1:]:
    module = importlib.import_module(f"benchmarks.bench_{name}")
    rows += [[name, r.case, r.value, r.unit] for r in module.run()]
print(json.dumps(rows))
"""


def _run(tree: Path, names: list[str]) -> dict[tuple[str, str, str], float]:
    """One run of the benchmarks ``names`` in ``tree``: ``(group, case, unit) -> value``."""
    environment = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run(
        [sys.executable, "-c", _RUNNER, *names],
        cwd=tree,
        env=environment,
        capture_output=True,
        text=True,
        check=True,
    )
    rows = json.loads(done.stdout.strip().splitlines()[-1])
    return {(group, case, unit): float(value) for group, case, value, unit in rows}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.compare", description=__doc__)
    parser.add_argument("base", help="git revision to compare against (e.g. main~3)")
    parser.add_argument("names", nargs="+", help="benchmarks to run, e.g. simulate model")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds (default 3)")
    options = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="omni-bench-") as scratch:
        base = Path(scratch) / "base"
        subprocess.run(
            ["git", "worktree", "add", "--detach", "-q", str(base), options.base],
            cwd=HERE,
            check=True,
        )
        try:
            samples: dict[str, list[dict[tuple[str, str, str], float]]] = {"base": [], "new": []}
            for round_number in range(options.rounds):
                for label, tree in (("base", base), ("new", HERE)):
                    print(f"round {round_number + 1}: {label} ...", file=sys.stderr, flush=True)
                    samples[label].append(_run(tree, options.names))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=HERE)
    _print(samples, options.base)
    return 0


def _print(samples: dict[str, list[dict[tuple[str, str, str], float]]], base: str) -> None:
    keys = [k for k in samples["new"][0] if all(k in run for run in samples["base"])]
    width = max([len(case) for _, case, _ in keys] + [4])
    print(f"{'group':<12} {'case':<{width}} {'unit':<8} {base[:12]:>12} {'this tree':>12} ratio")
    for key in keys:
        old = statistics.median(run[key] for run in samples["base"])
        new = statistics.median(run[key] for run in samples["new"])
        ratio = f"{new / old:.3f}" if old else "n/a"
        print(f"{key[0]:<12} {key[1]:<{width}} {key[2]:<8} {old:>12.4g} {new:>12.4g} {ratio}")


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
