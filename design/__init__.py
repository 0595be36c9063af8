"""Gain design with python-control: PD, PID and switching bounds for the ISMC of eq. (52).

Not imported by ``import omni_toolbox`` (it loads python-control). Entry point
:func:`design.tune.tune`; the ``omni-toolbox tune`` command is its thin CLI.

Modules: :mod:`design.tune` (the steps), :mod:`design.record` (what it returns),
:mod:`design.envelope` (velocity envelopes), :mod:`design.loop_checks` (the
sampled-loop acceptance checks), :mod:`design.plant` (eq. (46) and its sampled, delayed loops),
:mod:`design.specs` (four PD spec forms), :mod:`design.pid` (the comparison
PID of eq. (36)), :mod:`design.uncertainty` (the box, re-exported from
:mod:`omni_toolbox.uncertainty`),
:mod:`design.perturbation` and :mod:`design.layer` (two bounds of ``delta``),
:mod:`design.bounds` (``rho``, ``Phi``), :mod:`design.analysis` (poles,
margins, transients), :mod:`design.report` (JSON and table).

Examples
--------
>>> from design import PoleSpec, tune
>>> design = tune(spec=PoleSpec(omega_n=10.0, zeta=1.0), sample_time=1e-3)
>>> design.gains.column("kp"), design.gains.column("ki_pid")
((100.0, 100.0, 100.0), (1000.0, 1000.0, 1000.0))
>>> round(design.axes[0].pd.phase_margin_deg, 1)
76.3
"""

from __future__ import annotations

from design.specs import LoopSpec, LQRSpec, PDSpec, PoleSpec, TransientSpec
from design.tune import Design, tune
from omni_toolbox.uncertainty import UncertaintySpec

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
