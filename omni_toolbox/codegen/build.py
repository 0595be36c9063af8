"""Compile exported C with the system compiler under the verification flags.

:data:`STRICT_FLAGS` are the flags every verification compiles with: ``-std=c99 -Wall -Wextra
-Werror -pedantic -O2``. A warning is a failure.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path

from omni_toolbox.compiled import CompileError

__all__ = ["STRICT_FLAGS", "CompileError", "compile_executable", "compile_shared", "run_tool"]

STRICT_FLAGS: tuple[str, ...] = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
"""The verification flags: C99, all warnings as errors."""


def run_tool(command: Sequence[str], *, cwd: Path | None = None, what: str) -> str:
    """Run ``command``; raise :class:`CompileError` with its first error line if it fails."""
    if shutil.which(command[0]) is None:
        raise CompileError(f"{what}: {command[0]!r} was not found on PATH")
    result = subprocess.run(list(command), cwd=cwd, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        lines = (result.stderr.strip() or result.stdout.strip() or "(no output)").splitlines()
        first = next((line for line in lines if "error" in line), lines[0])
        raise CompileError(f"{what} failed (exit {result.returncode}): {first}")
    return result.stdout


def compile_shared(
    sources: Sequence[Path],
    target: Path,
    *,
    include: Sequence[Path] = (),
    flags: Sequence[str] = (),
) -> ctypes.CDLL:
    """``cc STRICT_FLAGS -fPIC -shared sources -o target -lm``, loaded with :mod:`ctypes`."""
    command = ["cc", *STRICT_FLAGS, *flags, "-fPIC", "-shared"]
    command += [f"-I{p}" for p in include]
    command += [str(s) for s in sources] + ["-o", str(target), "-lm"]
    run_tool(command, what="cc")
    return ctypes.CDLL(str(target))


def compile_executable(
    sources: Sequence[Path],
    target: Path,
    *,
    include: Sequence[Path] = (),
    flags: Sequence[str] = (),
) -> Path:
    """``cc STRICT_FLAGS sources -o target -lm``; returns ``target``."""
    command = ["cc", *STRICT_FLAGS, *flags, *(f"-I{p}" for p in include)]
    command += [str(s) for s in sources] + ["-o", str(target), "-lm"]
    run_tool(command, what="cc")
    return target
