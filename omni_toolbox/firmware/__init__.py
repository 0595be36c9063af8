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
  (:mod:`omni_toolbox.firmware.profile`);
* the fixed-point export (:mod:`omni_toolbox.codegen.fixed`) on the target:
  :func:`run_fixed_pil` (back to back against the bit-accurate model, instructions
  per step, flash; :mod:`omni_toolbox.firmware.fixed_pil`), :func:`closed_loop_pil`
  (the closed loop with the plant on the target against the host loop;
  :mod:`omni_toolbox.firmware.fixed_pil_loop`) and :func:`fixed_pil_rows` (the
  ``export --real fixed --pil`` checks, :func:`fixed_pil_lines` / :func:`fixed_pil_json`).

Firmware sits above code generation: it imports :mod:`omni_toolbox.codegen`, never
the other way round.

The tools are Debian's ``gcc-arm-none-eabi``, ``libnewlib-arm-none-eabi`` and
``qemu-system-arm`` (:data:`DEBIAN_PACKAGES`); without them every entry point
raises :class:`~omni_toolbox.exceptions.ToolchainError` naming them.
"""

from __future__ import annotations

from omni_toolbox.firmware.fixed_pil import (
    FIXED_PIL_LIMITS,
    FixedPilResult,
    FixedPilRow,
    fixed_pil_json,
    fixed_pil_lines,
    fixed_pil_rows,
    run_fixed_pil,
)
from omni_toolbox.firmware.fixed_pil_loop import closed_loop_pil
from omni_toolbox.firmware.pil import run_pil
from omni_toolbox.firmware.profile import step_profile
from omni_toolbox.firmware.results import PIL_LIMITS, PilReport, TargetResult
from omni_toolbox.firmware.targets import TARGETS, Target, get_target
from omni_toolbox.firmware.toolchain import DEBIAN_PACKAGES, require_tools

__all__ = [
    "DEBIAN_PACKAGES",
    "FIXED_PIL_LIMITS",
    "PIL_LIMITS",
    "TARGETS",
    "FixedPilResult",
    "FixedPilRow",
    "PilReport",
    "Target",
    "TargetResult",
    "closed_loop_pil",
    "fixed_pil_json",
    "fixed_pil_lines",
    "fixed_pil_rows",
    "get_target",
    "require_tools",
    "run_fixed_pil",
    "run_pil",
    "step_profile",
]
