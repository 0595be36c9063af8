"""``omni-toolbox tune`` speed: the library call, the python-control import and the CLI end to end.

Targets: ``omni-toolbox tune`` with an uncertainty spec under 3 s (the certificate issue),
``omni-toolbox tune --fastest`` under 10 s (the design issue), as processes.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.harness import Row, median_seconds

_ROOT = Path(__file__).resolve().parents[1]
_UNCERTAINTY = _ROOT / "examples" / "uncertainty.toml"
# What the ``omni-toolbox`` console script runs.
_ENTRY = "import sys; from omni_toolbox.cli import main; main(sys.argv[1:])"
# The default robot with the example box is not certified (its drives saturate at the start
# of the paper scenarios): time the design all the same.
_UNCERTIFIED = ["--allow-saturation"]


def _subprocess_seconds(args: list[str], repeat: int = 5) -> float:
    samples = []
    for _ in range(repeat + 1):
        start = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True, cwd=_ROOT)
        samples.append(time.perf_counter() - start)
    return statistics.median(samples[1:])  # the first run warms the file cache


def run() -> list[Row]:
    """Median times of the design call (cold caches), the control import and the CLI."""
    import importlib

    from design import analysis, perturbation
    from design.tune import tune as tune_design

    # The proof's cache lives in design.setting (imported as a module: importlib is plain).
    tune_module = importlib.import_module("design.setting")
    from design.uncertainty import UncertaintySpec

    box = UncertaintySpec.from_toml(_UNCERTAINTY)

    def cold_tune() -> None:
        # The loop analyses and corner scalars are cached per process; clear
        # them so each run pays what one CLI invocation pays.
        analysis.analyse_loop.cache_clear()
        analysis.error_transient.cache_clear()
        analysis.l1_norm.cache_clear()
        perturbation._corner_scalars.cache_clear()
        perturbation._heading_tables.cache_clear()
        tune_module._proof.cache_clear()
        tune_design(uncertainty=box, allow_saturation=True)

    library = median_seconds(cold_tune, repeat=5)

    def cold_layer() -> None:
        analysis.analyse_loop.cache_clear()
        analysis.error_transient.cache_clear()
        analysis.l1_norm.cache_clear()
        perturbation._corner_scalars.cache_clear()
        perturbation._heading_tables.cache_clear()
        tune_module._proof.cache_clear()
        tune_design(uncertainty=box, bound="layer", allow_saturation=True)

    layer = median_seconds(cold_layer, repeat=5)
    python = sys.executable
    import_control = _subprocess_seconds([python, "-c", "import control"])
    bare = _subprocess_seconds([python, "-c", "pass"])
    cli = _subprocess_seconds(
        [python, "-c", _ENTRY, "tune", "--uncertainty", str(_UNCERTAINTY), "--json", *_UNCERTIFIED]
    )
    cli_layer = _subprocess_seconds(
        [
            python,
            "-c",
            _ENTRY,
            "tune",
            "--uncertainty",
            str(_UNCERTAINTY),
            "--bound",
            "layer",
            *_UNCERTIFIED,
        ]
    )
    fastest = _subprocess_seconds(
        [python, "-c", _ENTRY, "tune", "--uncertainty", str(_UNCERTAINTY), "--fastest", "--json"],
        repeat=3,
    )
    shaped = _subprocess_seconds(
        [python, "-c", _ENTRY, "tune", "--uncertainty", str(_UNCERTAINTY), "--start", "shaped"],
        repeat=3,
    )
    return [
        Row("design.tune.tune, cold caches", library, "s"),
        Row("design.tune.tune bound=layer, cold caches", layer, "s"),
        Row("python -c pass", bare, "s"),
        Row("python -c 'import control'", import_control, "s", "part of the CLI time"),
        Row(
            "omni-toolbox tune --uncertainty --json",
            cli,
            "s",
            f"target < 3 s; {cli / import_control:.2f}x the control import",
        ),
        Row(
            "omni-toolbox tune --uncertainty --bound layer",
            cli_layer,
            "s",
            f"target < 3 s; {cli_layer / import_control:.2f}x the control import",
        ),
        Row(
            "omni-toolbox tune --uncertainty --fastest --json",
            fastest,
            "s",
            f"target < 10 s; {fastest / cli_layer:.2f}x one tune",
        ),
        Row(
            "omni-toolbox tune --uncertainty --start shaped",
            shaped,
            "s",
            f"certified at omega_n 10; {shaped / cli_layer:.2f}x one step-start tune",
        ),
    ]
