"""Speed of the symbolic derivation (``python -m benchmarks derivation``).

Target: the whole derivation plus every proof under 3 s. SymPy
caches sub-results in memory, so a second run in one process is faster than
the first; the "fresh process" rows measure the first run, in a new
interpreter, including the import of SymPy, which is what a user of
``omni-toolbox derive --check`` waits for.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

from benchmarks.harness import Row, median_seconds

_FRESH = """
import time
start = time.perf_counter()
from derivation.ismc import derive_ismc, prove_ismc
from derivation.kane import derive_kane
from derivation.model import derive
from derivation.proofs import applicable_proofs, prove_routes_agree
imported = time.perf_counter()
for angles in {layouts}:
    model = derive(wheel_angles=angles)
    kane = derive_kane(wheel_angles=model.wheel_angles, symbols=model.symbols)
    for proof in applicable_proofs(model):
        if proof.function is prove_routes_agree:
            prove_routes_agree(model, kane=kane)
        else:
            proof.function(model)
prove_ismc(derive_ismc())
print(imported - start, time.perf_counter() - imported)
"""

_PAPER = "[(0, 2 * __import__('sympy').pi / 3, 4 * __import__('sympy').pi / 3)]"
_BOTH = _PAPER[:-1] + ", [__import__('sympy').pi * k / 2 for k in range(4)]]"


def _fresh(layouts: str, repeat: int = 3) -> tuple[float, float]:
    """Median (import, derive + prove) seconds in a new interpreter."""
    samples = []
    for _ in range(repeat):
        out = subprocess.run(
            [sys.executable, "-c", _FRESH.format(layouts=layouts)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        samples.append((float(out[0]), float(out[1])))
    return (
        statistics.median(s[0] for s in samples),
        statistics.median(s[1] for s in samples),
    )


def _cli_seconds(repeat: int = 3) -> float:
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-c",
                "from omni_toolbox.cli import main; main(['derive', '--check'])",
            ],
            capture_output=True,
            check=True,
        )
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)


def run() -> list[Row]:
    import sympy as sp

    from derivation.checks import run_checks
    from derivation.ismc import derive_ismc, prove_ismc
    from derivation.kane import derive_kane
    from derivation.model import derive
    from derivation.proofs import applicable_proofs, prove_routes_agree

    square = tuple(sp.pi * k / 2 for k in range(4))

    def everything(angles: tuple[object, ...] | None = None) -> None:
        model = derive() if angles is None else derive(wheel_angles=angles)
        kane = derive_kane(wheel_angles=model.wheel_angles, symbols=model.symbols)
        for proof in applicable_proofs(model):
            if proof.function is prove_routes_agree:
                prove_routes_agree(model, kane=kane)
            else:
                proof.function(model)
        prove_ismc(derive_ismc())

    paper = derive()
    import_s, fresh_paper = _fresh(_PAPER)
    _, fresh_both = _fresh(_BOTH)
    cli = _cli_seconds()
    target = "target < 3 s"
    return [
        Row("fresh: import sympy + derivation", import_s, "s"),
        Row("fresh: paper derive + kane + all proofs + ISMC", fresh_paper, "s", target),
        Row("fresh: paper and 4-wheel, all of the above", fresh_both, "s", target),
        Row("fresh: omni-toolbox derive --check (process)", cli, "s", "incl. numeric checks"),
        Row("warm: derive() paper", median_seconds(derive, repeat=5), "s"),
        Row(
            "warm: derive_kane paper",
            median_seconds(
                lambda: derive_kane(wheel_angles=paper.wheel_angles, symbols=paper.symbols),
                repeat=5,
            ),
            "s",
        ),
        Row(
            "warm: derive_ismc + prove_ismc",
            median_seconds(lambda: prove_ismc(derive_ismc()), repeat=5),
            "s",
        ),
        Row("warm: paper, everything", median_seconds(everything, repeat=5), "s", target),
        Row(
            "warm: 4-wheel, everything",
            median_seconds(lambda: everything(square), repeat=5),
            "s",
            target,
        ),
        Row("warm: run_checks(samples=10)", median_seconds(run_checks, repeat=3), "s"),
    ]
