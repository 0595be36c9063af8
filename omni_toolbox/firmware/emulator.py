"""Run firmware under ``qemu-system-arm``; count executed instructions exactly.

QEMU models no cycles, but with ``-singlestep -d exec,nochain`` it logs one
``Trace`` line per executed instruction (every translation block is one
instruction and none is chained to the next), so counting lines counts
instructions. (QEMU 8.1 renamed ``-singlestep`` to ``-accel
tcg,one-insn-per-tb=on``; the version decides which is passed.)
:func:`instructions` runs an image that way; differencing two images that
differ only in how often they call the step gives the instructions of the step
alone, free of start-up and I/O (:mod:`omni_toolbox.firmware.pil`).

Every run has a timeout; QEMU runs by :func:`omni_toolbox.compile_cache.run_process`,
so one stopped (a timeout, Ctrl-C) gets SIGTERM and 2 s before SIGKILL. The trace is
written to the caller's directory and removed after counting.
"""

from __future__ import annotations

import functools
import re
import subprocess
from bisect import bisect_right
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from omni_toolbox.compile_cache import run_process
from omni_toolbox.exceptions import ToolchainError
from omni_toolbox.firmware.targets import Target

__all__ = ["instructions", "profile", "run_image"]

_PC = re.compile(rb"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/")


def _command(elf: Path, target: Target) -> list[str]:
    return [
        "qemu-system-arm",
        "-M",
        target.board,
        "-kernel",
        str(elf),
        "-display",
        "none",
        "-monitor",
        "none",
        "-serial",
        "none",
        "-semihosting-config",
        "enable=on,target=native",
    ]


def run_image(
    elf: Path,
    target: Target,
    *,
    cwd: Path,
    timeout: float = 120.0,
    expect: Sequence[str] = (),
) -> str:
    """Run ``elf`` on the target's board in ``cwd`` (semihosting files live there).

    Returns what the firmware wrote to the console. :class:`ToolchainError` if QEMU
    fails, the firmware exits nonzero (a fault included), the run exceeds ``timeout``
    or a file of ``expect`` (names in ``cwd`` the firmware writes) is missing after it:
    a QEMU that exits without running the image (one line naming QEMU and the
    image, not the temporary folder).
    """
    try:
        result = run_process(_command(elf, target), cwd=cwd, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise ToolchainError(
            f"qemu-system-arm -M {target.board} {elf.name} did not finish within {timeout:g} s"
        ) from None
    except UnicodeDecodeError:
        raise ToolchainError(
            f"qemu-system-arm -M {target.board} {elf.name} wrote a console output that is not text"
        ) from None
    output = result.stdout + result.stderr
    if result.returncode != 0:
        first = output.strip().splitlines()[0] if output.strip() else "(no output)"
        raise ToolchainError(
            f"{elf.name} on {target.board} exited with status {result.returncode}: {first}"
        )
    missing = [name for name in expect if not (cwd / name).is_file()]
    if missing:
        raise ToolchainError(
            f"qemu-system-arm -M {target.board} exited without running {elf.name} (it wrote"
            f" no {missing[0]}); check that qemu-system-arm runs (Debian package"
            " qemu-system-arm)"
        )
    return output


@functools.cache
def _one_instruction_per_block() -> tuple[str, ...]:
    output = run_process(["qemu-system-arm", "--version"]).stdout
    match = re.search(r"version (\d+)\.(\d+)", output)
    version = (int(match.group(1)), int(match.group(2))) if match else (0, 0)
    return ("-accel", "tcg,one-insn-per-tb=on") if version >= (8, 1) else ("-singlestep",)


def _trace(elf: Path, target: Target, cwd: Path, timeout: float) -> Path:
    trace = cwd / f"{elf.stem}.trace"
    command = [*_command(elf, target), *_one_instruction_per_block()]
    command += ["-d", "exec,nochain", "-D", str(trace)]
    try:
        result = run_process(command, cwd=cwd, timeout=timeout)
    except subprocess.TimeoutExpired:
        trace.unlink(missing_ok=True)
        raise ToolchainError(
            f"traced qemu-system-arm -M {target.board} {elf.name} did not finish"
            f" within {timeout:g} s"
        ) from None
    except UnicodeDecodeError:
        trace.unlink(missing_ok=True)
        raise ToolchainError(
            f"traced qemu-system-arm -M {target.board} {elf.name} wrote a console output"
            " that is not text"
        ) from None
    if result.returncode != 0:
        trace.unlink(missing_ok=True)
        raise ToolchainError(f"traced {elf.name} on {target.board} exited {result.returncode}")
    if not trace.is_file():
        raise ToolchainError(
            f"traced qemu-system-arm -M {target.board} exited without running {elf.name} (it"
            " wrote no trace); check that qemu-system-arm runs (Debian package qemu-system-arm)"
        )
    return trace


def instructions(elf: Path, target: Target, *, cwd: Path, timeout: float = 300.0) -> int:
    """Instructions ``elf`` executes from reset to its semihosting exit."""
    trace = _trace(elf, target, cwd, timeout)
    try:
        with trace.open("rb") as lines:
            return sum(1 for line in lines if line.startswith(b"Trace "))
    finally:
        trace.unlink(missing_ok=True)


def profile(
    elf: Path, target: Target, symbols: list[tuple[int, int, str]], *, cwd: Path, timeout: float
) -> Counter[str]:
    """Executed instructions of ``elf`` per function (``symbols`` from ``symbol_table``)."""
    starts = [address for address, _, _ in symbols]
    counts: Counter[int] = Counter()
    trace = _trace(elf, target, cwd, timeout)
    try:
        with trace.open("rb") as lines:
            for line in lines:
                match = _PC.match(line)
                if match:
                    counts[int(match.group(1), 16)] += 1
    finally:
        trace.unlink(missing_ok=True)
    by_function: Counter[str] = Counter()
    for pc, n in counts.items():
        i = bisect_right(starts, pc) - 1
        inside = i >= 0 and pc < symbols[i][0] + max(symbols[i][1], 2)
        by_function[symbols[i][2] if inside else f"0x{pc:08x}"] += n
    return by_function
