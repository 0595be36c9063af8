"""The uncertainty box, :class:`omni_toolbox.uncertainty.UncertaintySpec`, under its old name.

The spec lives in the core (:mod:`omni_toolbox.uncertainty`) so that the
simulator and the application can use it without importing the design stage;
this module keeps ``from design.uncertainty import UncertaintySpec`` working.
"""

from __future__ import annotations

from omni_toolbox.uncertainty import RELATIVE_PARAMETERS, WEAKEST_SIGNS, UncertaintySpec

__all__ = ["RELATIVE_PARAMETERS", "WEAKEST_SIGNS", "UncertaintySpec"]
