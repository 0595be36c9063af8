"""Gain design with python-control: PD, PID and switching bounds for the ISMC of eq. (52).

Not imported by ``import omni_toolbox`` (it loads python-control). Entry point
:func:`design.tune.tune`; the ``omni-toolbox tune`` command is its thin CLI.

Modules: :mod:`design.tune` (the steps, the choice of bound), :mod:`design.candidate`
(one bound carried through), :mod:`design.axes` (one axis), :mod:`design.record`
(what it returns), :mod:`design.certificate` (authority, voltage needed, certified
or not), :mod:`design.transient` (the initial error's transient),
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
>>> from design import PoleSpec, UncertaintySpec, tune
>>> small = UncertaintySpec(mass=0.05, inertia=0.05, torque_constant=0.02,
...                         armature_resistance=0.05, wheel_radius=0.01, force=1, torque=0.1)
>>> design = tune(spec=PoleSpec(omega_n=4.0, zeta=1.0), uncertainty=small)
>>> design.gains.column("kp"), design.gains.column("ki_pid")
((16.0, 16.0, 16.0), (64.0, 64.0, 64.0))
>>> design.certified, design.bound_used
(True, 'layer')
>>> round(design.axes[0].pd.phase_margin_deg, 1)
76.3

The default robot at ``omega_n = 10`` on the paper's scenarios saturates its
drives during the initial transient, so :func:`tune` refuses it unless told
``allow_saturation=True``; the design is then marked not certified:

>>> tune(allow_saturation=True).gains.certified
False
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
