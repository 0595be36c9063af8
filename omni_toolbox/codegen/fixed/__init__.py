"""Fixed-point C of the control laws for processors without an FPU.

The baked law of :mod:`omni_toolbox.laws` is lowered from its CasADi instruction
list to integer-only C99 (``int32`` values, ``int64`` products):

* :mod:`.ranges`: the declared operating range (:class:`OperatingRange`);
* :mod:`.graph`: the CasADi instruction list as a graph, and its rewrites;
* :mod:`.nodes`, :mod:`.program`: interval analysis, a Q format per value, lowering;
* :mod:`.trig`: sin/cos of a binary angle (table + interpolation, stated error);
* :mod:`.law`: the step and reset of one law (:func:`fixed_law`);
* :mod:`.model`: the bit-accurate NumPy model, with overflow and saturation counts;
* :mod:`.emit`, :mod:`.files`: the C text; :mod:`.harness`: the C driven by ctypes;
* :mod:`.export`: writes an export; :mod:`.verify`: its verification;
* :mod:`.montecarlo`: the model on campaign plants; :mod:`.pil`, :mod:`.pil_loop`: on
  emulated Cortex-M (back to back and instructions; closed loop with the plant on target).
"""

from __future__ import annotations

from omni_toolbox.codegen.fixed.law import FixedLaw, fixed_law
from omni_toolbox.codegen.fixed.ranges import DEFAULT_RANGE, OperatingRange, operating_range

__all__ = ["DEFAULT_RANGE", "FixedLaw", "OperatingRange", "fixed_law", "operating_range"]
