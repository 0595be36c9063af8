"""Fixed-point C of the control laws for processors without an FPU.

The law of :mod:`omni_toolbox.laws` (baked, or with run-time parameters) is lowered from
its CasADi instruction list to integer-only C99 (``int32`` values, ``int64`` products),
in three stages, each a subpackage:

* :mod:`.lowering`: the declared operating range, run-time parameters, the graph of the
  CasADi instruction list, interval analysis and a Q format per value (:func:`fixed_law`,
  :class:`FixedLaw`), the operation table (:mod:`.lowering.ops`: each operation's NumPy
  integers and C text side by side, the rounding defined once) and the bit-accurate model;
* :mod:`.c_text`: the C text (statements, helpers, parameter text, the two files);
* :mod:`.checks`: random inputs, the error against double, the range limits, the C driven
  by ctypes, the verification, the model on campaign plants.

:mod:`.export` writes an export (all three). On emulated Cortex-M (back to back and
instructions; closed loop with the plant on target) the export runs in
:mod:`omni_toolbox.firmware` (``run_fixed_pil``, ``closed_loop_pil``): firmware sits
above code generation, which imports nothing of it.
"""

from __future__ import annotations

from omni_toolbox.codegen.fixed.lowering.law import FixedLaw, fixed_law
from omni_toolbox.codegen.fixed.lowering.ranges import (
    DEFAULT_RANGE,
    OperatingRange,
    operating_range,
)

__all__ = ["DEFAULT_RANGE", "FixedLaw", "OperatingRange", "fixed_law", "operating_range"]
