"""The exported ISMC step on emulated Cortex-M: instructions per step, flash, stack.

``python -m benchmarks firmware``. The float export (default robot and gains) is
built with ``arm-none-eabi-gcc`` and run under ``qemu-system-arm`` by
:func:`omni_toolbox.firmware.run_pil` (1,000 back-to-back inputs and both paper
scenarios, which must pass; the figures do not depend on the input count):

* **instructions per step**, exact: the difference of the traced instruction
  counts of two builds that step 16 inputs once or twice, over 16. QEMU models no
  cycles; every instruction takes at least one cycle, so instructions / clock is
  a lower bound on the time of a step.
* **flash**: ``arm-none-eabi-size`` text + data of the controller object, and
  what newlib's libm adds (``sinf``/``cosf`` and their argument reduction, from
  the linker map);
* **stack**: ``-fstack-usage`` over the object's call graph, and the painted stack
  on the target (libm included).

Target: Cortex-M4F at most 300 instructions per step. The ``shared trig`` rows
rewrite the export's ``cosf``/``sinf`` pair into one reduction
(:mod:`omni_toolbox.firmware.trig`), a measurement of that generator change.
Without the cross tools the module reports one row saying so.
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
        shared = run_pil(result, ["cortex-m4f"], samples=1_000, shared_trig=True)
        small = run_pil(result, ["cortex-m4f"], samples=1_000, shared_trig=True, optimization="-Os")
    m4f, m0 = base.results
    (m4f_shared,) = shared.results
    (m4f_small,) = small.results
    passed = all(r.passed for r in (*base.results, m4f_shared, m4f_small))
    check = "" if passed else "; PIL FAILED"

    def verdict(value: float) -> str:
        return f"target <= {M4F_TARGET}: {'met' if value <= M4F_TARGET else 'NOT met'}{check}"

    m0_share = m0.instructions_per_step / M0_CLOCK / PERIOD
    return [
        Row(
            "M4F float step, -O2",
            m4f.instructions_per_step,
            "instr",
            verdict(m4f.instructions_per_step),
        ),
        Row(
            "M4F float step, -O2, shared trig",
            m4f_shared.instructions_per_step,
            "instr",
            verdict(m4f_shared.instructions_per_step) + " (one sin/cos reduction)",
        ),
        Row(
            "M4F float step, -Os, shared trig",
            m4f_small.instructions_per_step,
            "instr",
            verdict(m4f_small.instructions_per_step),
        ),
        Row("M4F controller flash", m4f.text_bytes + m4f.data_bytes, "B", "text + data, -O2"),
        Row("M4F libm flash", m4f.libm_bytes, "B", "newlib sinf/cosf + reduction"),
        Row(
            "M4F stack",
            m4f.stack_bytes,
            "B",
            f"-fstack-usage; painted {m4f.stack_bytes_measured} B with libm",
        ),
        Row(
            "M0 float step, -O2",
            m0.instructions_per_step,
            "instr",
            f">= {100 * m0_share:.0f}% of a {PERIOD * 1e3:g} ms period at"
            f" {M0_CLOCK / 1e6:g} MHz{check}",
        ),
        Row("M0 controller flash", m0.text_bytes + m0.data_bytes, "B", "text + data, -O2"),
        Row("M0 libm flash", m0.libm_bytes, "B", "newlib soft-float sinf/cosf"),
        Row(
            "M0 stack",
            m0.stack_bytes,
            "B",
            f"-fstack-usage; painted {m0.stack_bytes_measured} B with libm",
        ),
    ]
