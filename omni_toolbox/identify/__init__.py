"""Identification of the robot from logged runs: excite, play, identify.

From logged wheel voltages and encoder counts to a robot file, confidence
intervals and an uncertainty box for ``tune`` (what the logs can determine:
:mod:`omni_toolbox.identify.physical`):

* :func:`design_excitation` (``omni-toolbox excite``): a per-wheel voltage
  profile that drives every body axis within a travel limit;
* :func:`play` (``omni-toolbox play``): that profile open loop on the
  simulated robot, logged in the :mod:`~omni_toolbox.identify.logs` format;
* :func:`identify` (``omni-toolbox identify``): equation-error start,
  output-error fit of eq. (9) (:mod:`~omni_toolbox.identify.output_error`),
  physical parameters and what the logs cannot determine
  (:mod:`~omni_toolbox.identify.physical`), fit % on held-out logs and the
  residual diagnostics with their verdict (:mod:`~omni_toolbox.identify.diagnostics`);
* :func:`uncertainty_box`: the box whose relative errors cover the intervals.
"""

from __future__ import annotations

from omni_toolbox.identify.box import uncertainty_box, uncertainty_text, write_uncertainty
from omni_toolbox.identify.diagnostics import Diagnostics
from omni_toolbox.identify.excitation import Excitation, design_excitation
from omni_toolbox.identify.identification import Identification, check_excitation, identify
from omni_toolbox.identify.logs import Log, read_log, read_profile, write_log
from omni_toolbox.identify.physical import FIXABLE, GROUPS
from omni_toolbox.identify.play import play
from omni_toolbox.identify.report import plot_fit, report_text

__all__ = [
    "FIXABLE",
    "GROUPS",
    "Diagnostics",
    "Excitation",
    "Identification",
    "Log",
    "check_excitation",
    "design_excitation",
    "identify",
    "play",
    "plot_fit",
    "read_log",
    "read_profile",
    "report_text",
    "uncertainty_box",
    "uncertainty_text",
    "write_log",
    "write_uncertainty",
]
