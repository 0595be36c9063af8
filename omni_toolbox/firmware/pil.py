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
   The stack is also measured on the target by painting it (deepest step,
   libm included).
3. **Closed loop** on the target: the paper's scenarios, the controller against
   the nominal plant of eq. (9) in double precision (RK4 over ``T_s``, voltage
   held) in the same firmware; the largest and the final difference of the
   position error ``P_des - P_w`` from the host run of the same program, m.
4. **Instructions per step**, exact: two count builds step each of
   ``count_samples`` inputs from a table in flash once or twice (two states, the
   same inputs); the difference of their traced instruction counts
   (:func:`omni_toolbox.firmware.emulator.instructions`) over ``count_samples``.
"""

from __future__ import annotations

import math
import tempfile
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen import ExportResult
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.firmware import emulator, harness, toolchain
from omni_toolbox.firmware.targets import Target, get_target

__all__ = ["PIL_LIMITS", "PilReport", "TargetResult", "run_pil"]

Array = npt.NDArray[np.float64]

PIL_LIMITS: dict[str, dict[str, float]] = {
    "float": {"voltage": 1e-4, "s": 1e-5, "loop": 1e-5},
    "double": {"voltage": 1e-9, "s": 1e-9, "loop": 1e-9},
}
"""Largest allowed target-host differences: voltage (V), ``s`` and state (relative), loop (m)."""

_S_FLOOR = 1e-3


@dataclass(frozen=True)
class TargetResult:
    """The PIL figures of one export on one target (units in the names)."""

    target: Target
    real: str
    instructions_per_step: float
    text_bytes: int
    data_bytes: int
    bss_bytes: int
    stack_bytes: int
    stack_bytes_measured: int
    max_voltage_difference: float
    max_s_relative_difference: float
    max_state_relative_difference: float
    status_mismatches: int
    closed_loop_max_difference_m: float
    closed_loop_final_difference_m: float
    samples: int

    @property
    def passed(self) -> bool:
        """Every difference within :data:`PIL_LIMITS` (NaN fails) and equal statuses."""
        limits = PIL_LIMITS[self.real]
        pairs = (
            (self.max_voltage_difference, limits["voltage"]),
            (self.max_s_relative_difference, limits["s"]),
            (self.max_state_relative_difference, limits["s"]),
            (self.closed_loop_max_difference_m, limits["loop"]),
            (self.closed_loop_final_difference_m, limits["loop"]),
        )
        return self.status_mismatches == 0 and all(
            math.isfinite(v) and v <= limit for v, limit in pairs
        )

    def to_dict(self) -> dict[str, object]:
        """The JSON record of this target."""
        return {
            "target": self.target.name,
            "board": self.target.board,
            "real": self.real,
            "instructions_per_step": self.instructions_per_step,
            "text_bytes": self.text_bytes,
            "data_bytes": self.data_bytes,
            "bss_bytes": self.bss_bytes,
            "stack_bytes": self.stack_bytes,
            "stack_bytes_measured": self.stack_bytes_measured,
            "max_voltage_difference": self.max_voltage_difference,
            "max_s_relative_difference": self.max_s_relative_difference,
            "max_state_relative_difference": self.max_state_relative_difference,
            "status_mismatches": self.status_mismatches,
            "closed_loop_max_difference_m": self.closed_loop_max_difference_m,
            "closed_loop_final_difference_m": self.closed_loop_final_difference_m,
            "samples": self.samples,
            "passed": self.passed,
        }


@dataclass(frozen=True)
class PilReport:
    """The PIL results of one export, one row per target."""

    api: str
    real: str
    optimization: str
    results: tuple[TargetResult, ...]

    @property
    def passed(self) -> bool:
        """Every target passed."""
        return all(r.passed for r in self.results)

    def to_dict(self) -> dict[str, object]:
        """The JSON form: ``{"api", "real", "optimization", "passed", "targets": [...]}``."""
        return {
            "api": self.api,
            "real": self.real,
            "optimization": self.optimization,
            "passed": self.passed,
            "targets": [r.to_dict() for r in self.results],
        }

    def format(self) -> str:
        """The table: one row per target, limits in the header."""
        limits = PIL_LIMITS[self.real]
        head = (
            f"processor in the loop: {self.api} ({self.real}, arm-none-eabi-gcc"
            f" {self.optimization}) against the host build; limits |dV| <= {limits['voltage']:.0e}"
            f" V, s {limits['s']:.0e} rel., loop {limits['loop']:.0e} m"
        )
        columns = (
            f"  {'target':<11} {'board':<11} {'instr/step':>10} {'text':>6} {'data':>5}"
            f" {'bss':>4} {'stack':>5} {'(meas.)':>7} {'max |dV| V':>10} {'s rel.':>8}"
            f" {'loop max m':>10} {'loop end m':>10}  result"
        )
        rows = [
            f"  {r.target.name:<11} {r.target.board:<11} {r.instructions_per_step:>10.1f}"
            f" {r.text_bytes:>6} {r.data_bytes:>5} {r.bss_bytes:>4} {r.stack_bytes:>5}"
            f" {r.stack_bytes_measured:>7} {r.max_voltage_difference:>10.2e}"
            f" {r.max_s_relative_difference:>8.1e} {r.closed_loop_max_difference_m:>10.2e}"
            f" {r.closed_loop_final_difference_m:>10.2e}  {'ok' if r.passed else 'FAIL'}"
            for r in self.results
        ]
        units = "  (text, data, bss: the controller object, bytes; stack: -fstack-usage, bytes;"
        units += " meas.: painted, libm included)"
        tail = "  => " + ("PASSED" if self.passed else "FAILED")
        return "\n".join([head, columns, *rows, units, tail])


def _relative(a: Array, b: Array) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), _S_FLOOR))) if a.size else 0.0


@dataclass(frozen=True)
class _Host:
    steps: harness.StepOutputs
    loops: list[Array]


def _prepare(
    directory: Path, result: ExportResult, inputs: Array, scenarios: tuple[str, ...]
) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    harness.copy_sources(directory)
    harness.write_config(directory, result)
    harness.write_inputs(directory, result, inputs, scenarios)


def _loop_lengths(result: ExportResult, scenarios: tuple[str, ...]) -> tuple[int, ...]:
    from omni_toolbox.scenarios import SCENARIOS

    t_s = result.spec.gains.sample_time
    return tuple(round(SCENARIOS[n].duration / t_s) + 1 for n in scenarios)


def _host_run(
    directory: Path, result: ExportResult, timeout: float, lengths: tuple[int, ...]
) -> _Host:
    exe = directory / "pil_host"
    command = ["cc", "-std=c99", "-O2", "-DPIL_HOST", f"-I{result.directory}", f"-I{directory}"]
    command += [str(directory / "harness.c"), str(result.source), "-o", str(exe), "-lm"]
    toolchain.run(command, cwd=directory)
    toolchain.run([str(exe)], cwd=directory, timeout=timeout)
    return _Host(
        steps=harness.read_steps(directory, result), loops=harness.read_loop(directory, lengths)
    )


def _target_run(
    directory: Path,
    result: ExportResult,
    target: Target,
    host: _Host,
    *,
    optimization: str,
    flags: Sequence[str],
    table: Array,
    lengths: tuple[int, ...],
    timeout: float,
) -> TargetResult:
    include = [result.directory, directory]
    script = harness.write_linker_script(directory, target)
    harness.write_table(directory, result, table)
    compile_ = toolchain.compile_object
    controller = compile_(
        result.source,
        target,
        directory / f"{result.api}.o",
        optimization=optimization,
        include=include,
        flags=flags,
    )
    size = toolchain.object_size(controller)
    stack = toolchain.stack_usage(controller.with_suffix(".ci"), f"{result.api}_step")
    startup = compile_(directory / "startup.c", target, directory / "startup.o", include=include)
    objects = {}
    for name, defines in (
        ("pil", ()),
        ("count1", ("-DPIL_COPIES=1",)),
        ("count2", ("-DPIL_COPIES=2",)),
    ):
        main = compile_(
            directory / "harness.c",
            target,
            directory / f"{name}_main.o",
            include=include,
            flags=defines,
        )
        objects[name] = toolchain.link(
            [startup, main, controller], target, script, directory / f"{name}.elf"
        )
    emulator.run_image(objects["pil"], target, cwd=directory, timeout=timeout)
    steps = harness.read_steps(directory, result)
    loops = harness.read_loop(directory, lengths)
    measured = int(np.fromfile(directory / "stack.out", dtype=np.uint32)[0])
    counts = [
        emulator.instructions(objects[n], target, cwd=directory, timeout=timeout)
        for n in ("count1", "count2")
    ]
    loop_max = max(float(np.max(np.abs(a - b))) for a, b in zip(loops, host.loops, strict=True))
    loop_end = max(
        float(np.max(np.abs(a[-1] - b[-1]))) for a, b in zip(loops, host.loops, strict=True)
    )
    return TargetResult(
        target=target,
        real=result.spec.real,
        instructions_per_step=(counts[1] - counts[0]) / len(table),
        text_bytes=size.text,
        data_bytes=size.data,
        bss_bytes=size.bss,
        stack_bytes=stack,
        stack_bytes_measured=measured,
        max_voltage_difference=float(np.max(np.abs(steps.voltage - host.steps.voltage))),
        max_s_relative_difference=_relative(steps.s, host.steps.s),
        max_state_relative_difference=_relative(steps.x_next, host.steps.x_next),
        status_mismatches=int(np.sum(steps.status != host.steps.status)),
        closed_loop_max_difference_m=loop_max,
        closed_loop_final_difference_m=loop_end,
        samples=len(steps.voltage),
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
    count_samples: int = 16,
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
        Inputs of the instruction-count builds.
    timeout : float
        Seconds allowed for each tool and emulator run.

    Raises
    ------
    ToolchainError
        A tool is missing (one line naming the Debian packages), fails or times out.
    ParameterError
        Bad target name, ``samples``, ``count_samples`` or ``optimization``.
    """
    chosen = [get_target(name) for name in dict.fromkeys(targets)]
    if not chosen:
        raise ParameterError("pil targets must name at least one target, got none")
    for name, value in (("samples", samples), ("count_samples", count_samples)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ParameterError(f"{name} must be an integer >= 1, got {value!r}")
    if optimization not in toolchain.OPTIMIZATIONS:
        raise ParameterError(
            f"optimization must be one of {', '.join(toolchain.OPTIMIZATIONS)}, got {optimization!r}"
        )
    toolchain.require_tools()
    names = tuple(scenarios)
    inputs = harness.operating_inputs(samples, result.spec.n_state, seed=seed)
    lengths = _loop_lengths(result, names)
    with tempfile.TemporaryDirectory(prefix="omni-pil-") as scratch:
        root = Path(scratch)
        _prepare(root / "host", result, inputs, names)
        host = _host_run(root / "host", result, timeout, lengths)
        rows = []
        for target in chosen:
            directory = root / target.name
            _prepare(directory, result, inputs, names)
            rows.append(
                _target_run(
                    directory,
                    result,
                    target,
                    host,
                    optimization=optimization,
                    flags=tuple(flags),
                    table=inputs[:count_samples],
                    lengths=lengths,
                    timeout=timeout,
                )
            )
    return PilReport(
        api=result.api, real=result.spec.real, optimization=optimization, results=tuple(rows)
    )


def step_profile(
    result: ExportResult,
    target_name: str,
    *,
    optimization: str = "-O2",
    flags: Sequence[str] = (),
    count_samples: int = 16,
    timeout: float = 300.0,
) -> Counter[str]:
    """Instructions per step by function (count builds differenced), for finding the cost."""
    target = get_target(target_name)
    toolchain.require_tools()
    table = harness.operating_inputs(count_samples, result.spec.n_state)
    with tempfile.TemporaryDirectory(prefix="omni-pil-profile-") as scratch:
        directory = Path(scratch)
        _prepare(directory, result, table, ())
        include = [result.directory, directory]
        script = harness.write_linker_script(directory, target)
        harness.write_table(directory, result, table)
        controller = toolchain.compile_object(
            result.source,
            target,
            directory / f"{result.api}.o",
            optimization=optimization,
            include=include,
            flags=flags,
        )
        startup = toolchain.compile_object(
            directory / "startup.c", target, directory / "startup.o", include=include
        )
        per_copy = []
        for copies in (1, 2):
            main = toolchain.compile_object(
                directory / "harness.c",
                target,
                directory / f"count{copies}_main.o",
                include=include,
                flags=(f"-DPIL_COPIES={copies}",),
            )
            elf = toolchain.link(
                [startup, main, controller], target, script, directory / f"count{copies}.elf"
            )
            symbols = toolchain.symbol_table(elf)
            per_copy.append(emulator.profile(elf, target, symbols, cwd=directory, timeout=timeout))
    difference: Counter[str] = Counter()
    for name in set(per_copy[0]) | set(per_copy[1]):
        delta = (per_copy[1][name] - per_copy[0][name]) / count_samples
        if delta:
            difference[name] = delta  # type: ignore[assignment]
    return difference
