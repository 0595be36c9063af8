"""The exported ISMC step on emulated Cortex-M: instructions per step, flash, stack.

``python -m benchmarks firmware``. The float export (default robot and gains) is
built with ``arm-none-eabi-gcc`` and run under ``qemu-system-arm`` by
:func:`omni_toolbox.firmware.run_pil` (1,000 back-to-back inputs and both paper
scenarios, which must pass; the figures do not depend on the input count):

* **instructions per step**, exact: the difference of the traced instruction
  counts of two builds that step 64 inputs once or twice, over 64. QEMU models no
  cycles; every instruction takes at least one cycle, so instructions / clock is
  a lower bound on the time of a step.
* **flash**: ``arm-none-eabi-size`` text + data of the controller object, what of
  it the linked image keeps, and what newlib's libm adds (``sinf``/``cosf``, the
  export's fallback for headings beyond 8192 rad; from the linker map);
* **stack**: ``-fstack-usage`` over the object's call graph, and the painted stack
  on the target (libm included).

Target: Cortex-M4F at most 300 instructions per step. Without the cross tools the
module reports one row saying so.
"""

from __future__ import annotations

import tempfile

from benchmarks.harness import Row
from omni_toolbox.codegen import export_controller
from omni_toolbox.exceptions import ToolchainError
from omni_toolbox.firmware import require_tools, run_pil
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

M4F_TARGET = 300
"""Instructions per step allowed on the Cortex-M4F."""
M0_CLOCK = 48e6
"""Hz, a typical Cortex-M0(+) clock."""
PERIOD = 1e-3
"""s, the sample time of the default gains."""


def run() -> list[Row]:
    try:
        require_tools()
    except ToolchainError as error:
        return [Row("firmware tools", float("nan"), "", f"skipped: {error}")]
    with tempfile.TemporaryDirectory(prefix="omni-bench-firmware-") as scratch:
        result = export_controller(RobotParams.default(), Gains.default(), scratch, real="float")
        base = run_pil(result, ["cortex-m4f", "cortex-m0"], samples=1_000)
        small = run_pil(result, ["cortex-m4f"], samples=1_000, optimization="-Os")
    m4f, m0 = base.results
    (m4f_small,) = small.results
    check = "" if base.passed and small.passed else "; PIL FAILED"

    def verdict(value: float) -> str:
        return f"target <= {M4F_TARGET}: {'met' if value <= M4F_TARGET else 'NOT met'}{check}"

    m0_share = m0.instructions_per_step / M0_CLOCK / PERIOD
    rows = [
        Row(
            "M4F float step, -O2",
            m4f.instructions_per_step,
            "instr",
            verdict(m4f.instructions_per_step),
        ),
        Row(
            "M4F float step, -Os",
            m4f_small.instructions_per_step,
            "instr",
            verdict(m4f_small.instructions_per_step),
        ),
        Row(
            "M0 float step, -O2",
            m0.instructions_per_step,
            "instr",
            f">= {100 * m0_share:.0f}% of a {PERIOD * 1e3:g} ms period at"
            f" {M0_CLOCK / 1e6:g} MHz{check}",
        ),
    ]
    for name, row in (("M4F", m4f), ("M0", m0)):
        rows += [
            Row(
                f"{name} controller flash",
                row.text_bytes + row.data_bytes,
                "B",
                f"text + data of the object, -O2; {row.linked_bytes} B linked",
            ),
            Row(
                f"{name} libm flash",
                row.libm_bytes,
                "B",
                "newlib libm: sinf/cosf for headings beyond 8192 rad",
            ),
            Row(
                f"{name} stack",
                row.stack_bytes,
                "B",
                f"-fstack-usage; {row.stack_bytes_measured} B painted on the target",
            ),
        ]
    return rows
