"""The on-disk cache of compiled libraries, and the C compiler that fills it.

Location: ``$OMNI_TOOLBOX_CACHE`` if set, else ``~/.cache/omni-toolbox``. Each
library ``<name>-<key>.so`` is named by the SHA-256 of its generated source and
the compiler command, so a stale library is never picked up, and comes with a
record ``<name>-<key>.so.json`` of its size and SHA-256. A library is checked
against its record before it is loaded: a truncated or altered one (which
would crash the process in the dynamic loader, e.g. by SIGBUS) or one that fails
to load is rebuilt once, with a one-line note on stderr naming the cache.

Compiler: ``$CC`` if set (split like a shell word list, e.g. ``CC="clang -m64"``),
else ``cc``. It is called as ``$CC -O2 -fPIC -shared -fopenmp ...``; a compiler
without OpenMP gives a single-threaded build (one-line note). An unwritable
cache folder falls back to a temporary one, deleted when the process exits
(one-line note).
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from omni_toolbox.exceptions import CompileError

__all__ = [
    "CompilerMissingError",
    "Entry",
    "build_library",
    "cache_directory",
    "compiler_command",
    "fallback_directory",
    "note",
    "verified",
]

# -fvisibility=hidden lets the compiler inline CasADi's helpers (fmin, fmax, the step
# itself) into the loop; -fno-math-errno lets it merge sin/cos into sincos. Neither
# changes IEEE arithmetic.
FLAGS: Final = (
    "-O2",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-fno-semantic-interposition",
    "-fno-math-errno",
)
OPENMP: Final = "-fopenmp"

_NOTES: set[str] = set()
_NOTE_LOCK = threading.Lock()
_FALLBACK: list[Path] = []


class CompilerMissingError(CompileError):
    """No C compiler could be started (``$CC`` or ``cc`` not found)."""


def note(message: str) -> None:
    """Print ``note: message`` on stderr once per process (one line)."""
    with _NOTE_LOCK:
        if message in _NOTES:
            return
        _NOTES.add(message)
    print(f"note: {message}", file=sys.stderr)


def cache_directory() -> Path:
    """Where compiled libraries are cached on disk (``$OMNI_TOOLBOX_CACHE`` or ``~/.cache``)."""
    root = os.environ.get("OMNI_TOOLBOX_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "omni-toolbox"


def compiler_command() -> tuple[str, ...]:
    """The C compiler as an argument list: ``$CC`` split into words, or ``("cc",)``."""
    words = shlex.split(os.environ.get("CC", "") or "cc")
    return tuple(words) or ("cc",)


def fallback_directory() -> Path:
    """A temporary cache for this process, removed at exit (for an unwritable cache)."""
    with _NOTE_LOCK:
        if not _FALLBACK:
            path = Path(tempfile.mkdtemp(prefix="omni-toolbox-cache-"))
            atexit.register(shutil.rmtree, path, ignore_errors=True)
            _FALLBACK.append(path)
        return _FALLBACK[0]


@dataclass(frozen=True, slots=True)
class Entry:
    """A library in the cache: ``path`` and its record ``path.json`` (size, SHA-256)."""

    path: Path

    @property
    def record(self) -> Path:
        """The record file beside the library."""
        return self.path.with_name(self.path.name + ".json")


def _digest(path: Path) -> tuple[int, str]:
    data = path.read_bytes()
    return len(data), hashlib.sha256(data).hexdigest()


def verified(entry: Entry) -> bool | None:
    """``True`` if the library matches its record, ``False`` if not, ``None`` if absent."""
    if not entry.path.exists():
        return None
    try:
        record = json.loads(entry.record.read_text())
        size, digest = _digest(entry.path)
        return bool(record["size"] == size and record["sha256"] == digest)
    except (OSError, ValueError, KeyError, TypeError):
        return False


def run_process(
    command: list[str], *, cwd: Path | None = None, timeout: float | None = None
) -> subprocess.CompletedProcess[str]:
    """``subprocess.run(command, capture_output=True, text=True)``, stopped gracefully.

    Interrupted (Ctrl-C, SIGTERM raised in this thread, a timeout), the tool gets SIGTERM
    and up to 2 s to finish, SIGKILL after: a compiler driver stopped by SIGKILL (what
    ``subprocess.run`` sends) leaves its temporary files and its running passes behind.
    """
    with subprocess.Popen(
        command, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    ) as process:
        try:
            stdout, stderr = process.communicate(timeout=timeout)
        except BaseException:
            process.terminate()
            try:
                process.communicate(timeout=2.0)
            except BaseException:
                process.kill()
                process.wait()
            raise
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


def _run(command: list[str]) -> subprocess.CompletedProcess[str]:
    try:
        return run_process(command)
    except (FileNotFoundError, PermissionError, NotADirectoryError):
        raise CompilerMissingError(f"no C compiler: {command[0]!r} could not be started") from None


def build_library(source: str, entry: Entry, *, openmp: bool = True) -> bool:
    """Compile ``source`` into ``entry`` and record its size and hash; True if with OpenMP.

    The library is written under a scratch name in the same folder and moved in
    place atomically, so concurrent processes never see half a file.

    Raises
    ------
    CompilerMissingError
        If the compiler cannot be started.
    CompileError
        If it fails (its first error line).
    OSError
        If the folder cannot be written.
    """
    compiler = list(compiler_command())
    folder = entry.path.parent
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as scratch:
        c_file = Path(scratch) / "step.c"
        c_file.write_text(source)
        partial = Path(scratch) / entry.path.name

        def compile_with(extra: list[str]) -> subprocess.CompletedProcess[str]:
            command = [*compiler, *FLAGS, *extra, str(c_file), "-o", str(partial), "-lm"]
            return _run(command)

        result = compile_with([OPENMP] if openmp else [])
        with_openmp = openmp and result.returncode == 0
        if openmp and result.returncode != 0:
            # A compiler without OpenMP fails on -fopenmp (or omp.h); the driver
            # builds without it, single-threaded.
            plain = compile_with([])
            if plain.returncode == 0:
                note(
                    f"the C compiler {' '.join(compiler)!r} has no OpenMP; "
                    "compiled simulations run single-threaded"
                )
                result = plain
        if result.returncode != 0:
            first = (result.stderr.strip().splitlines() or ["(no output)"])[0]
            raise CompileError(f"{' '.join(compiler)} failed to compile the step function: {first}")
        size, digest = _digest(partial)
        record = Path(scratch) / entry.record.name
        record.write_text(json.dumps({"size": size, "sha256": digest, "openmp": with_openmp}))
        os.replace(partial, entry.path)
        os.replace(record, entry.record)
    return with_openmp
