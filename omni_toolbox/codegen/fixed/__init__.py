"""Fixed-point C of the control laws for processors without an FPU.

The law of :mod:`omni_toolbox.laws` (baked, or with run-time parameters) is lowered from
its CasADi instruction list to integer-only C99 (``int32`` values, ``int64`` products):

* :mod:`.ranges`: the declared operating range (:class:`OperatingRange`);
* :mod:`.parameters`: run-time parameters, their declared box and the law's split into
  ``setup(p) -> q`` and the step; :mod:`.coefficients`: that split in coefficient form
  (each product of parameters alone one element of ``q``);
* :mod:`.graph`: the CasADi instruction list as a graph, and its rewrites;
* :mod:`.nodes`, :mod:`.program`: interval analysis, a Q format per value, lowering;
  :mod:`.accumulators` (the integral updates in int64),
  :mod:`.products` (products by constants, the Cortex-M0 economies) and :mod:`.runtime_ops`
  (divisions and roots of the setup, clamps of two run-time values);
* :mod:`.trig`: sin/cos of a binary angle (table + cubic interpolation);
* :mod:`.law`, :mod:`.lowered`: the lowering of one law (:func:`fixed_law`) and what it
  makes, :class:`FixedLaw` (step, reset and setup, their formats and evaluation);
* :mod:`.model`: the bit-accurate NumPy model, with overflow and saturation counts;
* :mod:`.inputs`, :mod:`.accuracy`: random inputs of the ranges; the error against double;
* :mod:`.emit`, :mod:`.helpers`, :mod:`.files`, :mod:`.parameter_text`: the C text;
  :mod:`.harness`: the C driven by ctypes;
* :mod:`.export`: writes an export; :mod:`.verify`: its verification;
* :mod:`.montecarlo`: the model on campaign plants. On emulated Cortex-M (back to back
  and instructions; closed loop with the plant on target) the export runs in
  :mod:`omni_toolbox.firmware` (``run_fixed_pil``, ``closed_loop_pil``): firmware sits
  above code generation, which imports nothing of it.
"""

from __future__ import annotations

from omni_toolbox.codegen.fixed.law import FixedLaw, fixed_law
from omni_toolbox.codegen.fixed.ranges import DEFAULT_RANGE, OperatingRange, operating_range

__all__ = ["DEFAULT_RANGE", "FixedLaw", "OperatingRange", "fixed_law", "operating_range"]
