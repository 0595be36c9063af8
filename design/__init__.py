"""Gain design with python-control: PD, PID and switching bounds for the ISMC of eq. (52).

Not imported by ``import omni_toolbox`` (it loads python-control). Entry point
:func:`design.tune.tune`; the ``omni-toolbox tune`` command is its thin CLI.
"""

from __future__ import annotations

from design.specs import LoopSpec, LQRSpec, PDSpec, PoleSpec, TransientSpec
from design.tune import Design, tune
from design.uncertainty import UncertaintySpec

__all__ = [
    "Design",
    "LQRSpec",
    "LoopSpec",
    "PDSpec",
    "PoleSpec",
    "TransientSpec",
    "UncertaintySpec",
    "tune",
]
