"""Processor-in-the-loop: one export, built for Cortex-M targets and run under QEMU.

:func:`run_pil` ``(result, targets, ...) -> PilReport`` does, per target:

1. **Build.** The controller ``<api>.c`` alone into one object
   (``arm-none-eabi-gcc -std=c99 -O2 -ffunction-sections -fdata-sections`` and the
   core's flags): its ``arm-none-eabi-size`` (text, data, bss) and its deepest
   stack from ``-fstack-usage`` over its own call graph (``-fcallgraph-info=su``;
   libm's frames are not in the object and count 0 there). The harness
   (``data/harness.c``), start-up and newlib's ``libm`` are linked around it.
2. **Back to back** against the host build of the same harness (``cc -O2``) on
   ``samples`` inputs spanning the operating range
   (:func:`~omni_toolbox.firmware.harness.operating_inputs`), moved in and out of
   the emulator with semihosting file I/O in batches of 16: the largest voltage
   difference (V), the largest ``s`` difference relative to ``max(|s|, 1e-3)``
   (the scale below which ``s`` is noise against the boundary layers), the same
   for the next state, and the status codes (equal). Limits in :data:`PIL_LIMITS`.
   When the step returns a status, 1 % more inputs (at least 8) carry a NaN or an
   infinity (:func:`~omni_toolbox.firmware.harness.fault_inputs`): target and host
   must give the same outputs and status there too (NaN equal to NaN).
   The stack is also measured on the target by painting it (deepest step,
   libm included).
3. **Closed loop** on the target: the paper's scenarios, the controller against
   the plant of the export's example (eq. (9) from the project's CasADi model, one
   RK4 step over ``T_s`` with the voltage held, printed to C in double precision)
   in the same firmware; the largest and the final difference of the
   position error ``P_des - P_w`` from the host run of the same program, m.
4. **Instructions per step**, exact: two count builds step each of
   ``count_samples`` inputs from a table in flash once or twice (two states, the
   same inputs); the difference of their traced instruction counts
   (:func:`omni_toolbox.firmware.emulator.instructions`) over ``count_samples``.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen import ExportResult
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.firmware import emulator, harness, toolchain
from omni_toolbox.firmware.results import S_FLOOR, PilReport, TargetResult
from omni_toolbox.firmware.targets import Target, get_target
from omni_toolbox.scenarios import SCENARIOS

__all__ = ["HostRun", "Images", "build_images", "prepare", "run_host", "run_pil"]

Array = npt.NDArray[np.float64]


def _difference(a: Array, b: Array) -> Array:
    """``|a - b|``, 0 where both are NaN (or the same infinity), NaN where only one is."""
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    with np.errstate(invalid="ignore"):
        return np.where(same, 0.0, np.abs(a - b))


def _largest(a: Array, b: Array) -> float:
    return float(np.max(_difference(a, b))) if a.size else 0.0


def _relative(a: Array, b: Array) -> float:
    if not a.size:
        return 0.0
    with np.errstate(invalid="ignore"):
        return float(np.max(_difference(a, b) / np.maximum(np.abs(np.nan_to_num(b)), S_FLOOR)))


@dataclass(frozen=True)
class HostRun:
    """The outputs of the host build: back-to-back steps and closed-loop errors (m)."""

    steps: harness.StepOutputs
    loops: list[Array]


def prepare(
    directory: Path, result: ExportResult, inputs: Array, scenarios: tuple[str, ...]
) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    harness.copy_sources(directory)
    harness.write_config(directory, result)
    harness.write_plant(directory, result)
    harness.write_inputs(directory, result, inputs, scenarios)


def _loop_lengths(result: ExportResult, scenarios: tuple[str, ...]) -> tuple[int, ...]:
    t_s = result.spec.gains.sample_time
    return tuple(round(SCENARIOS[n].duration / t_s) + 1 for n in scenarios)


def run_host(
    directory: Path, result: ExportResult, *, scenarios: tuple[str, ...], timeout: float = 300.0
) -> HostRun:
    """Build the harness with ``cc -O2`` for the host and run it in ``directory``.

    ``directory`` comes from :func:`prepare` with the same ``scenarios``.
    """
    lengths = _loop_lengths(result, scenarios)
    exe = directory / "pil_host"
    command = ["cc", "-std=c99", "-O2", "-DPIL_HOST", f"-I{result.directory.resolve()}"]
    command += [f"-I{directory}"]
    command += [str(directory / "harness.c"), str(result.source.resolve()), "-o", str(exe), "-lm"]
    toolchain.run(command, cwd=directory)
    toolchain.run([str(exe)], cwd=directory, timeout=timeout)
    return HostRun(
        steps=harness.read_steps(directory, result), loops=harness.read_loop(directory, lengths)
    )


@dataclass(frozen=True)
class Images:
    """The ELF images and controller object of one target build."""

    controller: Path
    pil: Path
    count1: Path
    count2: Path


def build_images(
    directory: Path,
    result: ExportResult,
    target: Target,
    table: Array,
    *,
    optimization: str,
    flags: Sequence[str],
) -> Images:
    """The controller object, the PIL image and the two count images for ``target``."""
    # Absolute: the tools run in the build directory, the export may be given relative.
    include = [result.directory.resolve(), directory]
    script = harness.write_linker_script(directory, target)
    harness.write_table(directory, result, table)
    source = result.source.resolve()
    controller = toolchain.compile_object(
        source,
        target,
        directory / f"{result.api}.o",
        optimization=optimization,
        include=include,
        flags=flags,
    )
    startup = toolchain.compile_object(
        directory / "startup.c", target, directory / "startup.o", include=include
    )
    images = {}
    for name, defines in (
        ("pil", ()),
        ("count1", ("-DPIL_COPIES=1",)),
        ("count2", ("-DPIL_COPIES=2",)),
    ):
        main = toolchain.compile_object(
            directory / "harness.c",
            target,
            directory / f"{name}_main.o",
            include=include,
            flags=defines,
        )
        # The controller before the harness: at the same addresses in every image.
        images[name] = toolchain.link(
            [startup, controller, main], target, script, directory / f"{name}.elf"
        )
    return Images(controller=controller, **images)


def _target_run(
    directory: Path,
    result: ExportResult,
    target: Target,
    host: HostRun,
    *,
    optimization: str,
    flags: Sequence[str],
    table: Array,
    lengths: tuple[int, ...],
    faults: int,
    timeout: float,
) -> TargetResult:
    images = build_images(
        directory,
        result,
        target,
        table,
        optimization=optimization,
        flags=flags,
    )
    size = toolchain.object_size(images.controller)
    stack = toolchain.stack_usage(images.controller.with_suffix(".ci"), f"{result.api}_step")
    written = ("b2b.out", "loop.out", "stack.out")
    emulator.run_image(images.pil, target, cwd=directory, timeout=timeout, expect=written)
    steps = harness.read_steps(directory, result)
    loops = harness.read_loop(directory, lengths)
    measured = int(np.fromfile(directory / "stack.out", dtype=np.uint32)[0])
    counts = [
        emulator.instructions(image, target, cwd=directory, timeout=timeout)
        for image in (images.count1, images.count2)
    ]
    pairs = list(zip(loops, host.loops, strict=True))
    return TargetResult(
        target=target,
        real=result.spec.real,
        instructions_per_step=(counts[1] - counts[0]) / len(table),
        text_bytes=size.text,
        data_bytes=size.data,
        bss_bytes=size.bss,
        stack_bytes=stack,
        stack_bytes_measured=measured,
        linked_bytes=toolchain.object_bytes(images.pil.with_suffix(".map"), images.controller),
        libm_bytes=toolchain.library_bytes(images.count1.with_suffix(".map"), "libm.a"),
        max_voltage_difference=_largest(steps.voltage, host.steps.voltage),
        max_s_relative_difference=_relative(steps.s, host.steps.s),
        max_state_relative_difference=_relative(steps.x_next, host.steps.x_next),
        status_mismatches=int(np.sum(steps.status != host.steps.status)),
        closed_loop_max_difference_m=max(_largest(a, b) for a, b in pairs),
        closed_loop_final_difference_m=max(_largest(a[-1], b[-1]) for a, b in pairs),
        samples=len(steps.voltage) - faults,
        fault_samples=faults,
    )


def run_pil(
    result: ExportResult,
    targets: Sequence[str],
    *,
    samples: int = 10_000,
    seed: int = 0,
    scenarios: Sequence[str] = ("line", "circle"),
    optimization: str = "-O2",
    flags: Sequence[str] = (),
    count_samples: int = 64,
    timeout: float = 300.0,
) -> PilReport:
    """Build ``result`` for each of ``targets``, run it under QEMU, compare with the host.

    Parameters
    ----------
    result : ExportResult
        From :func:`omni_toolbox.codegen.export_controller`.
    targets : names in :data:`omni_toolbox.firmware.TARGETS`
        In the order of the report's rows; duplicates are run once.
    samples : int
        Back-to-back inputs (at least 1).
    seed : int
        Seed of those inputs.
    scenarios : names in :data:`omni_toolbox.scenarios.SCENARIOS`
        The closed-loop runs.
    optimization : {"-O2", "-Os", "-O3"}
        Optimisation level of the controller object on the target.
    flags : sequence of str
        Extra ``arm-none-eabi-gcc`` flags for the controller object.
    count_samples : int
        Inputs of the instruction-count builds
        (:func:`~omni_toolbox.firmware.harness.count_inputs`, from ``seed``).
    timeout : float
        Seconds allowed for each tool and emulator run.

    Raises
    ------
    ToolchainError
        A tool is missing (one line naming the Debian packages), fails or times out.
    ParameterError
        Bad target or scenario name, ``samples``, ``count_samples`` or ``optimization``.
    """
    chosen = [get_target(name) for name in dict.fromkeys(targets)]
    if not chosen:
        raise ParameterError("pil targets must name at least one target, got none")
    for name, value in (("samples", samples), ("count_samples", count_samples)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ParameterError(f"{name} must be an integer >= 1, got {value!r}")
    if optimization not in toolchain.OPTIMIZATIONS:
        raise ParameterError(
            f"optimization must be one of {', '.join(toolchain.OPTIMIZATIONS)},"
            f" got {optimization!r}"
        )
    names = tuple(scenarios)
    unknown = [name for name in names if name not in SCENARIOS]
    if unknown:
        raise ParameterError(
            f"scenarios must be names in {', '.join(SCENARIOS)},"
            f" got {', '.join(map(repr, unknown))}"
        )
    toolchain.require_tools()
    inputs = harness.operating_inputs(samples, result.spec.n_state, seed=seed)
    if harness.returns_status(result):
        # A step with a status has a fail-safe path: run it too, on both builds.
        faults = max(8, samples // 100)
        inputs = np.concatenate(
            [inputs, harness.fault_inputs(faults, result.spec.n_state, seed=seed)]
        )
    else:
        faults = 0
    lengths = _loop_lengths(result, names)
    with tempfile.TemporaryDirectory(prefix="omni-pil-") as scratch:
        root = Path(scratch)
        prepare(root / "host", result, inputs, names)
        host = run_host(root / "host", result, scenarios=names, timeout=timeout)
        rows = []
        for target in chosen:
            directory = root / target.name
            prepare(directory, result, inputs, names)
            rows.append(
                _target_run(
                    directory,
                    result,
                    target,
                    host,
                    optimization=optimization,
                    flags=tuple(flags),
                    table=harness.count_inputs(count_samples, result.spec.n_state, seed=seed),
                    lengths=lengths,
                    faults=faults,
                    timeout=timeout,
                )
            )
    return PilReport(
        api=result.api, real=result.spec.real, optimization=optimization, results=tuple(rows)
    )
