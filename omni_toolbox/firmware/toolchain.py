"""The cross toolchain: find it, compile and link for a :class:`Target`, sizes and stack.

Everything runs ``arm-none-eabi-gcc`` (Debian ``gcc-arm-none-eabi``, with newlib's
``libm`` from ``libnewlib-arm-none-eabi``) and ``arm-none-eabi-size``/``nm`` from
binutils. The controller is compiled on its own into one object so that its size
(``arm-none-eabi-size``) and its stack (``-fstack-usage`` and
``-fcallgraph-info=su``) are the controller's alone, without the harness or libm.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from omni_toolbox.compile_cache import run_process
from omni_toolbox.exceptions import ToolchainError
from omni_toolbox.firmware.targets import Target

__all__ = [
    "DEBIAN_PACKAGES",
    "OPTIMIZATIONS",
    "ObjectSize",
    "compile_object",
    "library_bytes",
    "link",
    "object_bytes",
    "object_size",
    "require_tools",
    "run",
    "stack_usage",
    "symbol_table",
]

DEBIAN_PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")
"""The Debian packages that provide the cross compiler, newlib and the emulator."""

OPTIMIZATIONS = ("-O2", "-Os", "-O3")
"""The optimisation levels a PIL build may use."""

_TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm", "qemu-system-arm")

HOST_COMPILER = ("cc", "gcc")
"""The host C compiler the PIL compares against (its build of the export) and its Debian
package."""

COMMON_FLAGS: tuple[str, ...] = ("-std=c99", "-ffunction-sections", "-fdata-sections")
"""Flags of every target compilation besides the core and the optimisation level."""


def require_tools() -> None:
    """Raise :class:`ToolchainError` (one line naming the tool and its package) if a tool
    is missing or does not run.

    The cross tools and QEMU (:data:`DEBIAN_PACKAGES`) and the host compiler ``cc``
    (Debian ``gcc``), each named with its own package; a cross compiler that is found but
    fails is named as such, not as a missing newlib.
    """
    compiler, package = HOST_COMPILER
    missing = [tool for tool in _TOOLS if shutil.which(tool) is None]
    no_compiler = shutil.which(compiler) is None
    if missing:
        also = f" and {compiler!r} ({package})" if no_compiler else ""
        packages = " ".join((*DEBIAN_PACKAGES, *([package] if no_compiler else [])))
        raise ToolchainError(
            f"processor-in-the-loop needs {', '.join(missing)}{also}, not found on PATH;"
            f" install the Debian packages {packages} (apt-get install {packages})"
        )
    if no_compiler:
        raise ToolchainError(
            f"processor-in-the-loop needs the host C compiler {compiler!r}, not found on PATH;"
            f" install the Debian package {package} (apt-get install {package})"
        )
    command = ["arm-none-eabi-gcc", "-mthumb", "-mcpu=cortex-m3", "-print-file-name=libm.a"]
    try:
        found = run_process(command, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise ToolchainError(f"arm-none-eabi-gcc does not run ({error})") from None
    if found.returncode != 0:
        lines = (found.stderr.strip() or found.stdout.strip() or "(no output)").splitlines()
        raise ToolchainError(
            f"arm-none-eabi-gcc does not run (exit {found.returncode}: {lines[0].strip()});"
            " reinstall the Debian package gcc-arm-none-eabi"
        )
    if not Path(found.stdout.strip()).is_absolute():
        raise ToolchainError(
            "processor-in-the-loop needs newlib's libm.a for arm-none-eabi-gcc, not found;"
            " install the Debian package libnewlib-arm-none-eabi"
            " (apt-get install libnewlib-arm-none-eabi)"
        )


def run(command: Sequence[str], *, cwd: Path | None = None, timeout: float = 120.0) -> str:
    """Run a tool; :class:`ToolchainError` with its first error line if it fails or hangs."""
    try:
        result = run_process(list(command), cwd=cwd, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise ToolchainError(f"{command[0]} did not finish within {timeout:g} s") from None
    if result.returncode != 0:
        lines = (result.stderr.strip() or result.stdout.strip() or "(no output)").splitlines()
        first = next((line for line in lines if "error" in line), lines[0])
        raise ToolchainError(f"{command[0]} failed (exit {result.returncode}): {first}")
    return result.stdout


def compile_object(
    source: Path,
    target: Target,
    output: Path,
    *,
    optimization: str = "-O2",
    include: Sequence[Path] = (),
    flags: Sequence[str] = (),
) -> Path:
    """``arm-none-eabi-gcc -c`` of one source for ``target``; also writes ``.su``/``.ci``."""
    command = ["arm-none-eabi-gcc", *target.cpu_flags, *COMMON_FLAGS, optimization, *flags]
    command += ["-fstack-usage", "-fcallgraph-info=su"]
    command += [f"-I{p}" for p in include] + ["-c", str(source), "-o", str(output)]
    run(command, cwd=output.parent)
    return output


def link(objects: Sequence[Path], target: Target, script: Path, output: Path) -> Path:
    """Link bare-metal: own start-up, newlib's ``libm``/``libc``, unused sections dropped."""
    command = ["arm-none-eabi-gcc", *target.cpu_flags, "-nostartfiles", "--specs=nosys.specs"]
    command += [f"-Wl,-T,{script}", "-Wl,--gc-sections", f"-Wl,-Map={output.with_suffix('.map')}"]
    command += [str(o) for o in objects] + ["-lm", "-o", str(output)]
    run(command, cwd=output.parent)
    return output


@dataclass(frozen=True, slots=True)
class ObjectSize:
    """``arm-none-eabi-size`` of one object, bytes (text includes read-only data)."""

    text: int
    data: int
    bss: int

    @property
    def flash(self) -> int:
        """text + data: what the object adds to flash."""
        return self.text + self.data


def object_size(path: Path) -> ObjectSize:
    """Berkeley sizes of ``path``."""
    line = run(["arm-none-eabi-size", str(path)]).strip().splitlines()[-1]
    text, data, bss = (int(v) for v in line.split()[:3])
    return ObjectSize(text=text, data=data, bss=bss)


_NODE = re.compile(r'node:\s*\{\s*title:\s*"([^"]+)"\s*label:\s*"([^"]*)"')
_EDGE = re.compile(r'edge:\s*\{\s*sourcename:\s*"([^"]+)"\s*targetname:\s*"([^"]+)"')
_BYTES = re.compile(r"(\d+) bytes \((static|dynamic|bounded)")


def stack_usage(callgraph: Path, root: str) -> int:
    """Deepest stack of ``root`` over the object's own call graph, bytes.

    Reads GCC's ``-fcallgraph-info=su`` file (frame sizes of ``-fstack-usage`` and the
    calls); functions outside the object (libm's ``sinf``, say) count 0 here.
    """
    text = callgraph.read_text()
    frames: dict[str, int] = {}
    for title, label in _NODE.findall(text):
        match = _BYTES.search(label)
        frames[title] = int(match.group(1)) if match else 0
    calls: dict[str, list[str]] = {}
    for source, destination in _EDGE.findall(text):
        calls.setdefault(source, []).append(destination)

    def deepest(name: str, seen: frozenset[str]) -> int:
        if name in seen:
            raise ToolchainError(f"recursion through {name} in {callgraph.name}")
        below = [deepest(c, seen | {name}) for c in calls.get(name, [])]
        return frames.get(name, 0) + max(below, default=0)

    key = next((t for t in frames if t == root or t.endswith(f":{root}")), None)
    if key is None:
        raise ToolchainError(f"{root} not found in {callgraph.name}")
    return deepest(key, frozenset())


_MAP_SECTION = re.compile(
    r"^ (\.(?:text|rodata|data)\S*)\s+0x[0-9a-f]+\s+0x([0-9a-f]+)\s+(\S+)$", re.MULTILINE
)


def _linked_sections(map_file: Path) -> list[tuple[int, str]]:
    """``(size, input file)`` of every code or data section the link kept (from the map)."""
    text = map_file.read_text()
    linked = text[text.find("Linker script and memory map") :]
    return [(int(size, 16), source) for _, size, source in _MAP_SECTION.findall(linked)]


def library_bytes(map_file: Path, library: str) -> int:
    """Bytes of code and data the link took from ``library`` (``libm.a``, say), from the map."""
    return sum(
        size
        for size, source in _linked_sections(map_file)
        if f"/{library}(" in source or source.startswith(f"{library}(")
    )


def object_bytes(map_file: Path, obj: Path) -> int:
    """Bytes of code and data the link kept of the object ``obj`` (unused sections dropped)."""
    return sum(size for size, source in _linked_sections(map_file) if Path(source) == obj)


def symbol_table(elf: Path) -> list[tuple[int, int, str]]:
    """``(address, size, name)`` of every sized function in ``elf``, by address."""
    rows = []
    for line in run(["arm-none-eabi-nm", "-S", "-n", "--defined-only", str(elf)]).splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tTwW":
            rows.append((int(parts[0], 16) & ~1, int(parts[1], 16), parts[3]))
    return rows
