"""Verify an export: strict compilation, C against Python, C in the loop, the example build.

:func:`verify_export` runs, on one :class:`~omni_toolbox.codegen.export.ExportResult`:

1. **Compilation** of ``<api>.c`` with a small test harness under
   ``cc -std=c99 -Wall -Wextra -Werror -pedantic -O2`` into a shared library,
   loaded with :mod:`ctypes` (:mod:`omni_toolbox.codegen.harness`); the
   wrapper's work arrays are checked against the sizes CasADi's functions need.
2. **Back-to-back** on ``samples`` random inputs (10,000 by default; one
   batched C call): ``<api>_reset`` against
   :meth:`omni_toolbox.control.Controller.initial_state` and ``<api>_step``
   against :meth:`~omni_toolbox.control.Controller.advance`
   (:mod:`omni_toolbox.codegen.backtoback`, which states the measures).
   Limits: 1e-12 (double), 1e-5 (float).
   **Fail-safe** (:mod:`omni_toolbox.codegen.failsafe`): NaN and Inf in every
   input, and (run-time parameters) rejected parameter vectors.
3. **Software in the loop** on the paper's scenarios: the compiled controller
   on the project's plant against the project's compiled simulator
   (:mod:`omni_toolbox.codegen.sil`).
4. **Build files**: ``make check`` in a copy of the export directory (builds
   the library and ``example/main.c`` with the strict flags and runs it), and
   optionally CMake configure + build.
"""

from __future__ import annotations

import dataclasses
import math
import re
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

from omni_toolbox.codegen.backtoback import back_to_back, random_inputs
from omni_toolbox.codegen.build import require_build_tools, run_tool
from omni_toolbox.codegen.checks import B2B_LIMITS, SIL_LIMITS, Check, VerificationReport
from omni_toolbox.codegen.example import FINAL_ERROR_KEY
from omni_toolbox.codegen.export import ExportResult
from omni_toolbox.codegen.failsafe import fail_safe
from omni_toolbox.codegen.harness import CompiledController, compile_controller
from omni_toolbox.codegen.sil import software_in_the_loop

__all__ = [
    "B2B_LIMITS",
    "SIL_LIMITS",
    "Check",
    "CompiledController",
    "VerificationReport",
    "compile_controller",
    "random_inputs",
    "verify_export",
    "verify_precisions",
]

_FINAL_ERROR = re.compile(rf"^{FINAL_ERROR_KEY}=(\S+)", re.MULTILINE)


# -- build files -----------------------------------------------------------------------------------


def _make_check(result: ExportResult, copy: Path) -> Check:
    """``make check`` in ``copy``, a copy of the export's own files (``result.files``).

    A failing build or example is a failed check, named with the example's own
    final-error line (or the build's last line when the example did not run).
    """
    require_build_tools(("make",), what="make check")
    for path in result.files:
        target = copy / path.relative_to(result.directory)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, target)
    run = subprocess.run(["make", "-s", "check"], cwd=copy, capture_output=True, text=True)
    match = _FINAL_ERROR.search(run.stdout)
    final = float(match.group(1)) if match else float("nan")
    name = "make check: example final position error"
    if run.returncode != 0:
        lines = [line for line in (run.stdout + run.stderr).splitlines() if line.strip()]
        verdict = next((line for line in lines if "final position error" in line), None)
        detail = verdict or (lines[-1] if lines else "no output")
        name += f" (make check failed, exit {run.returncode}: {detail.strip()})"
        final = final if math.isfinite(final) and final > 1e-3 else math.inf
    return Check(name, final, 1e-3, "m")


def _build_checks(result: ExportResult, scratch: Path, *, make: bool, cmake: bool) -> list[Check]:
    checks = []
    if make:
        checks.append(_make_check(result, scratch / "make"))
    if cmake:
        build = scratch / "cmake-build"
        run_tool(["cmake", "-S", str(result.directory), "-B", str(build)], what="cmake configure")
        run_tool(["cmake", "--build", str(build)], what="cmake build")
        checks.append(Check("cmake configure + build (0 = ok)", 0.0, 0.0))
    return checks


def verify_export(
    result: ExportResult,
    *,
    samples: int = 10_000,
    seed: int = 0,
    scenarios: Sequence[str] = ("line", "circle"),
    make: bool = True,
    cmake: bool = False,
    build_dir: str | Path | None = None,
) -> VerificationReport:
    """Compile, back-to-back test and run in the loop one export (module docstring).

    Parameters
    ----------
    result : ExportResult
        From :func:`omni_toolbox.codegen.export_controller`.
    samples : int
        Random inputs of the back-to-back test.
    seed : int
        Seed of those inputs.
    scenarios : names in :data:`omni_toolbox.scenarios.SCENARIOS`
        Software-in-the-loop runs; empty to skip.
    make, cmake : bool
        Also run ``make check`` / CMake configure + build in a scratch copy.
    build_dir : path, optional
        Where to compile; default a temporary directory, removed afterwards.

    Raises
    ------
    CompileError
        If the compiler, ``make`` or ``cmake`` fails (a failed check, not an exception,
        for every numeric comparison).
    """
    with tempfile.TemporaryDirectory(prefix="omni-verify-") as scratch:
        build = Path(build_dir) if build_dir is not None else Path(scratch)
        compiled = compile_controller(result, build)
        spec = result.spec
        checks = [Check("cc -std=c99 -Wall -Wextra -Werror -pedantic -O2 (0 = ok)", 0.0, 0.0)]
        # The sizes CasADi's functions need must fit the wrapper's static arrays (w is
        # not compared: the generated code keeps temporaries in locals, not in w).
        too_small = sum(
            any(
                need > have
                for need, have in zip(
                    (f.sz_arg(), f.sz_res(), f.sz_iw()), spec.code.work[:3], strict=True
                )
            )
            for f in spec.code.functions.functions
        )
        checks.append(Check("CasADi arg/res/iw sizes exceeding the arrays", too_small, 0.0))
        checks += back_to_back(compiled, samples, seed)
        checks += fail_safe(compiled, seed)
        if scenarios:
            checks += software_in_the_loop(compiled, scenarios)
        if make or cmake:
            checks += _build_checks(result, Path(scratch), make=make, cmake=cmake)
        return VerificationReport(
            api=result.api, real=spec.real, directory=result.directory, checks=tuple(checks)
        )


def verify_precisions(
    result: ExportResult, *, reals: Sequence[str] = ("double", "float"), **options: object
) -> list[VerificationReport]:
    """Verify ``result`` and the same export in the other ``reals`` (scratch directories).

    The export itself is verified in its own directory; each other precision is
    exported to a temporary directory with the same inputs and verified there.
    ``options`` go to :func:`verify_export`.
    """
    from omni_toolbox.codegen.export import export_controller

    spec = result.spec
    reports = [verify_export(result, **options)]  # type: ignore[arg-type]
    for real in reals:
        if real == spec.real:
            continue
        with tempfile.TemporaryDirectory(prefix=f"omni-export-{real}-") as scratch:
            twin = export_controller(
                spec.robot,
                spec.gains,
                scratch,
                kind=spec.kind,
                prefix=spec.prefix,
                real=real,  # type: ignore[arg-type]
                parametric=spec.parametric,
                robot_source=spec.robot_source,
                gains_source=spec.gains_source,
            )
            report = verify_export(twin, **options)  # type: ignore[arg-type]
            reports.append(dataclasses.replace(report, scratch=True))
    return reports
