"""Compile exported C with the system compiler under the verification flags.

:data:`STRICT_FLAGS` are the flags every verification compiles with: ``-std=c99 -Wall -Wextra
-Werror -pedantic -O2``. A warning is a failure.
"""

from __future__ import annotations

import ctypes
import shutil
from collections.abc import Sequence
from pathlib import Path

from omni_toolbox.compile_cache import run_process
from omni_toolbox.compiled import CompileError

__all__ = [
    "STRICT_FLAGS",
    "TOOL_PACKAGES",
    "CompileError",
    "compile_executable",
    "compile_shared",
    "require_build_tools",
    "run_tool",
]

STRICT_FLAGS: tuple[str, ...] = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
"""The verification flags: C99, all warnings as errors."""


TOOL_PACKAGES = {"cc": ("the C compiler", "gcc"), "make": ("the build tool", "make")}
"""The host tools a verification runs: what each is and its Debian package."""


def _missing(tool: str, what: str) -> str:
    kind, package = TOOL_PACKAGES.get(tool, ("", ""))
    install = f"; install the Debian package {package} (apt-get install {package})"
    name = f"{kind} {tool!r}" if kind else repr(tool)
    return f"{what} needs {name}, not found on PATH" + (install if package else "")


def require_build_tools(tools: Sequence[str], *, what: str) -> None:
    """Raise :class:`CompileError` (one line naming the first missing tool and its Debian
    package) unless every one of ``tools`` is on PATH; ``what`` names who needs them
    (``--verify``)."""
    for tool in tools:
        if shutil.which(tool) is None:
            raise CompileError(_missing(tool, what))


def run_tool(command: Sequence[str], *, cwd: Path | None = None, what: str) -> str:
    """Run ``command``; raise :class:`CompileError` with its first error line if it fails."""
    if shutil.which(command[0]) is None:
        raise CompileError(_missing(command[0], what))
    result = run_process(list(command), cwd=cwd)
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
