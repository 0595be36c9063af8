"""Processor-in-the-loop on emulated Cortex-M: build an export, run it under QEMU.

The public API:

* :func:`run_pil` ``(result, targets, ...) -> PilReport``: back to back against
  the host build, the paper's scenarios in closed loop on the target,
  instructions per step, the controller's flash and stack
  (:mod:`omni_toolbox.firmware.pil`);
* :data:`TARGETS`: ``cortex-m4f`` (``mps2-an386``), ``cortex-m3``
  (``mps2-an385``), ``cortex-m0`` (``microbit``)
  (:mod:`omni_toolbox.firmware.targets`);
* :func:`step_profile`: where the instructions of one step go, by function
  (:mod:`omni_toolbox.firmware.profile`).

The tools are Debian's ``gcc-arm-none-eabi``, ``libnewlib-arm-none-eabi`` and
``qemu-system-arm`` (:data:`DEBIAN_PACKAGES`); without them every entry point
raises :class:`~omni_toolbox.exceptions.ToolchainError` naming them.
"""

from __future__ import annotations

from omni_toolbox.firmware.pil import run_pil
from omni_toolbox.firmware.profile import step_profile
from omni_toolbox.firmware.results import PIL_LIMITS, PilReport, TargetResult
from omni_toolbox.firmware.targets import TARGETS, Target, get_target
from omni_toolbox.firmware.toolchain import DEBIAN_PACKAGES, require_tools

__all__ = [
    "DEBIAN_PACKAGES",
    "PIL_LIMITS",
    "TARGETS",
    "PilReport",
    "Target",
    "TargetResult",
    "get_target",
    "require_tools",
    "run_pil",
    "step_profile",
]
