"""The emulated processors of processor-in-the-loop runs: :data:`TARGETS`.

Each :class:`Target` is a core, the ``arm-none-eabi-gcc`` flags that select it,
and the QEMU board that emulates it with the board's memory map (code at 0x0 and
RAM at 0x20000000 on all three; the mps2 boards have 4 MB of each, the microbit
256 KB of flash and 16 KB of RAM).
"""

from __future__ import annotations

from dataclasses import dataclass

from omni_toolbox.exceptions import ParameterError

__all__ = ["TARGETS", "Target", "get_target"]


@dataclass(frozen=True, slots=True)
class Target:
    """One core on one emulated board.

    Attributes
    ----------
    name : str
        The ``--pil`` name (``cortex-m4f``, ...).
    board : str
        The ``qemu-system-arm -M`` machine.
    cpu_flags : tuple of str
        The core and floating-point ABI flags of ``arm-none-eabi-gcc``.
    flash_origin, flash_length, ram_origin, ram_length : int
        The memory map of the board, bytes.
    description : str
        One line for tables and help.
    """

    name: str
    board: str
    cpu_flags: tuple[str, ...]
    flash_origin: int
    flash_length: int
    ram_origin: int
    ram_length: int
    description: str

    @property
    def hard_float(self) -> bool:
        """True when single-precision arithmetic runs on an FPU."""
        return "-mfloat-abi=hard" in self.cpu_flags


_MB = 1024 * 1024

TARGETS: dict[str, Target] = {
    t.name: t
    for t in (
        Target(
            name="cortex-m4f",
            board="mps2-an386",
            cpu_flags=("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"),
            flash_origin=0x0,
            flash_length=4 * _MB,
            ram_origin=0x20000000,
            ram_length=4 * _MB,
            description="Cortex-M4F, single-precision FPU (mps2-an386)",
        ),
        Target(
            name="cortex-m3",
            board="mps2-an385",
            cpu_flags=("-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"),
            flash_origin=0x0,
            flash_length=4 * _MB,
            ram_origin=0x20000000,
            ram_length=4 * _MB,
            description="Cortex-M3, soft float (mps2-an385)",
        ),
        Target(
            name="cortex-m0",
            board="microbit",
            cpu_flags=("-mcpu=cortex-m0", "-mthumb", "-mfloat-abi=soft"),
            flash_origin=0x0,
            flash_length=256 * 1024,
            ram_origin=0x20000000,
            ram_length=16 * 1024,
            description="Cortex-M0, soft float, 16 KB RAM (microbit, nRF51)",
        ),
    )
}
"""The supported targets by ``--pil`` name."""


def get_target(name: object) -> Target:
    """The target called ``name``; :class:`ParameterError` naming the choices otherwise."""
    if not isinstance(name, str) or name not in TARGETS:
        raise ParameterError(f"pil target must be one of {', '.join(TARGETS)}, got {name!r}")
    return TARGETS[name]
