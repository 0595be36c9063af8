"""The whole gain design: :func:`tune` returns a :class:`Design` holding the Gains and the report.

Steps per axis (order ``conventions.AXES``):

1. PD gains ``(K_p, K_d)`` of eq. (47) from the spec (:mod:`design.specs`);
2. the PID of eq. (36) at the same bandwidth (:mod:`design.pid`);
3. ``delta`` from the uncertainty box, then ``rho`` and ``Phi``
   (:mod:`design.bounds`). ``bound="voltage"`` bounds ``|d|`` over the whole
   voltage range (:mod:`design.perturbation`); ``bound="layer"`` takes the
   ``U``- and ``e'``-dependent part of ``d`` into the linear boundary-layer
   loop: its ``Phi`` is the smallest the sampled proof allows (:mod:`design.layer`,
   :mod:`design.sampled`), for any wheel layout whose heading-dependent damping
   the proof can carry. The voltage bound is conservative and for stiffer robots
   its velocity fixed point may not converge (:mod:`design.envelope`);
4. the loops analysed by python-control (:mod:`design.analysis`): the PD, the
   PID and the ISMC inside its boundary layer (``AxisGains.equivalent_pid``),
   each in continuous time and sampled with one sample of delay;
5. the **certificate** (:mod:`design.certificate`): the worst-case voltage of
   every wheel on the design scenarios (``scenarios``, the paper's line and
   circle from their initial poses by default), for every plant of the box and
   every load within its bounds, against ``voltage_limit``. Both bounds assume
   the drives do not saturate; here that assumption is checked, by the
   sampled-data proof of :mod:`design.sampled`.

What is certified, and when
---------------------------
A design is certified when the sampled-data proof (:mod:`design.sampled`,
``docs/certificate.md``) applies, its ``Phi`` holds the proven bound of
``|s_k|`` and no wheel needs more than ``voltage_limit``: then, for every plant
of the box, loads within its bounds, ideal sensing and no computation delay, on
each design scenario from its initial pose over its duration, ``|s_k| <= Phi`` at
every sample, ``|e|`` stays within ``Design.sampled.error_peak`` and, over the last
second, ``Design.steady_error_bound``, and no wheel saturates. Otherwise :func:`tune` raises
:class:`~omni_toolbox.exceptions.SpecError` with one line naming the wheel, the
volts needed and available, the axis asking more than the drives give, and
what would fix it, unless ``allow_saturation=True``: then it returns the
design marked ``certified=False`` with that reason (``Design.certificate``,
``Gains.certified``, ``Gains.certificate``).

``bound="auto"`` (the default) uses the first bound that certifies, the
layer bound and then the voltage bound; when
none does, the one with the smaller voltage need (with ``allow_saturation``).
Both are certified by the same proof (:mod:`design.sampled`), which does not
depend on ``Phi``: the layer bound takes the smallest ``Phi`` the proof allows,
the voltage bound the ``Phi`` of its voltage-range ``delta``, certified only when
that ``Phi`` is at least the proven bound of ``|s_k|``.
``Design.bound_reason`` and ``Design.rejected`` say what it tried and why.

A spec the sample rate cannot honour raises
:class:`~omni_toolbox.exceptions.SpecError` with a one-line message: the
loop checks of :mod:`design.loop_checks`, and the sampled-data and
error-bound conflict of :mod:`design.bounds`. The velocity envelope that
``delta`` covers is described in :mod:`design.envelope`.

Modules: this one assembles the design; :mod:`design.verdict` chooses the bound and
answers whether a spec certifies; :mod:`design.start` the shaped start's join;
:mod:`design.setting` checks the options and
attaches the sampled proof (:mod:`design.sampled`); :mod:`design.candidate` carries one
bound through steps 3-5; :mod:`design.axes` designs one axis;
:mod:`design.record` holds what :func:`tune` returns (:class:`Design`);
:mod:`design.envelope` the envelopes; :mod:`design.transient` the initial
error's transient; :mod:`design.loop_checks` the acceptance checks.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from design.envelope import (
    ScenarioLike,
    reference_acceleration_envelope,
    reference_velocity_envelope,
)
from design.loop_checks import (
    MAX_BANDWIDTH_FRACTION,
    MIN_GAIN_MARGIN,
    MIN_PHASE_MARGIN_DEG,
)
from design.record import AxisDesign, BoundMethod, Design, spec_record
from design.setting import DEFAULT_MARGIN, DEFAULT_SCENARIOS, build_setting
from design.specs import PDSpec, PoleSpec
from design.start import Start
from design.transient import steady_residual
from design.verdict import REMEDY, NotCertifiedError, certifies, choose_bound, joined_options
from omni_toolbox.gains import DEFAULT_KAPPA, Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_SCENARIOS",
    "DEFAULT_SPEC",
    "MAX_BANDWIDTH_FRACTION",
    "MIN_GAIN_MARGIN",
    "MIN_PHASE_MARGIN_DEG",
    "REMEDY",
    "AxisDesign",
    "BoundMethod",
    "Design",
    "NotCertifiedError",
    "certifies",
    "reference_acceleration_envelope",
    "reference_velocity_envelope",
    "tune",
]

DEFAULT_SPEC = PoleSpec(omega_n=10.0, zeta=1.0)
"""``omega_n = 10 rad/s``, ``zeta = 1``: the spec of ``Gains.default()``."""


def tune(
    robot: RobotParams | None = None,
    spec: PDSpec | Sequence[PDSpec] = DEFAULT_SPEC,
    *,
    uncertainty: UncertaintySpec | None = None,
    sample_time: float = 1e-3,
    alpha: float = 1.0,
    kappa: float = DEFAULT_KAPPA,
    margin: float = DEFAULT_MARGIN,
    eta: float = 0.0,
    error_bound: tuple[float, float, float] | None = None,
    velocity_envelope: tuple[float, float, float] | None = None,
    voltage: float | None = None,
    bound: BoundMethod = "auto",
    acceleration_envelope: tuple[float, float, float] | None = None,
    scenarios: ScenarioLike | Sequence[ScenarioLike] = DEFAULT_SCENARIOS,
    allow_saturation: bool = False,
    start: Start = "step",
    join_time: float | Sequence[float] | None = None,
) -> Design:
    """Design PD, PID and switching gains for every axis, and certify them (module docstring).

    Parameters
    ----------
    robot : RobotParams, optional
        The nominal robot; default ``RobotParams.default()``.
    spec : PDSpec or sequence of 3 PDSpec
        One spec for every axis, or one per axis (x, y, theta).
    uncertainty : UncertaintySpec, optional
        Default ``UncertaintySpec.default()``.
    sample_time : float
        ``T_s``, s.
    alpha : float
        Integral pole of the comparison PID at ``alpha omega_n`` (:mod:`design.pid`).
    kappa : float
        ``T_s rho / Phi``, in (0, 1) (:mod:`design.bounds`).
    margin, eta : float
        ``rho = (1 + margin) delta + eta``; ``margin >= 0``, ``eta >= 0``.
    error_bound : tuple of 3 float, optional
        Target bounds of ``|e|`` in the last second, m, m, rad; None: no target. The
        design is certified only if the proven bound meets it; ``Phi`` is also kept
        at most ``target / ||h||_1`` (:mod:`design.bounds`).
    velocity_envelope : tuple of 3 float, optional
        Bound of ``|P_w'|``, m/s, m/s, rad/s; default from the design scenarios
        (:mod:`design.envelope`).
    voltage : float, optional
        Voltage range ``|u_k| <= V`` that the voltage bound covers; default the robot's limit.
    bound : {"auto", "voltage", "layer"}
        ``"voltage"``: ``delta`` bounds ``|d|`` over the voltage range
        (:mod:`design.perturbation`). ``"layer"``: the tighter bound for the
        linear boundary layer (:mod:`design.layer`).
        ``"auto"`` (default): the first that certifies (module docstring).
    acceleration_envelope : tuple of 3 float, optional
        Bound of ``|P_des''|`` for ``bound="layer"``, m/s^2, rad/s^2; default
        the design scenarios'.
    scenarios : str, Scenario or sequence of them
        The trajectories the design is for, each from its initial pose (at rest):
        names of ``omni_toolbox.scenarios`` or ``Scenario(name, trajectory,
        initial_pose, duration)`` for any ``Trajectory``. Default both paper scenarios.
    allow_saturation : bool
        Return a design whose drives saturate, marked not certified, instead of
        raising.
    start : {"step", "shaped"}
        ``"step"`` (default, the paper's): the reference is the scenario's path from
        ``t = 0``. ``"shaped"``: it starts at the robot's initial pose at rest and joins
        the path C2 by a join time the design chooses (:mod:`design.start`); the
        certificate covers the join.
    join_time : float or sequence of float, optional
        With ``start="shaped"``: the join time (s), one for every scenario or one per
        scenario, instead of the one :func:`design.start.join_time` chooses.

    Raises
    ------
    SpecError
        If the sample rate cannot honour the spec, or the design is not certified
        and ``allow_saturation`` is false (module docstring).
    """
    if start == "shaped" and join_time is None:
        join_time = joined_options(
            spec,
            dict(
                robot=robot, uncertainty=uncertainty, sample_time=sample_time, alpha=alpha,
                kappa=kappa, margin=margin, eta=eta, error_bound=error_bound,
                velocity_envelope=velocity_envelope, voltage=voltage, bound=bound,
                acceleration_envelope=acceleration_envelope, scenarios=scenarios,
                start=start,
            ),
        )["join_time"]  # fmt: skip
    specs, setting = build_setting(
        robot,
        spec,
        uncertainty=uncertainty,
        sample_time=sample_time,
        alpha=alpha,
        kappa=kappa,
        margin=margin,
        eta=eta,
        error_bound=error_bound,
        velocity_envelope=velocity_envelope,
        voltage=voltage,
        bound=bound,
        acceleration_envelope=acceleration_envelope,
        scenarios=scenarios,
        start=start,
        join_time=join_time,
    )
    chosen, reason, rejected = choose_bound(setting, bound, allow_saturation)
    record = spec_record(
        specs,
        sample_time,
        alpha,
        kappa,
        margin,
        eta,
        error_bound,
        chosen.perturbation,
        chosen.delta,
        chosen.bound,  # type: ignore[arg-type]
        scenarios=setting.names,
        joins=setting.joins,
    )
    certificate = chosen.certificate
    gains = Gains(
        sample_time=sample_time,
        axes=tuple(a.gains for a in chosen.axes),  # type: ignore[arg-type]
        robot=setting.robot,
        spec=record,
        uncertainty=setting.uncertainty.to_dict(),
        certified=certificate.certified,
        certificate=certificate.reason,
    )
    initial = [max(abs(float(c.error[i])) for c in setting.cases) for i in range(3)]
    kp_axes = np.array([a.gains.kp for a in chosen.axes])
    kd_axes = np.array([a.gains.kd for a in chosen.axes])
    residual = np.max([steady_residual(case, kp_axes, kd_axes) for case in setting.cases], axis=0)
    return Design(
        gains=gains,
        axes=chosen.axes,
        perturbation=chosen.perturbation,
        envelope_source=chosen.source,
        bound_method=chosen.bound,  # type: ignore[arg-type]
        layer=chosen.layer,
        certificate=certificate,
        bound_reason=reason,
        rejected=tuple(rejected),
        scenarios=setting.names,
        start=setting.start,
        join_times=setting.joins,
        initial_error=(initial[0], initial[1], initial[2]),
        steady_residual=(float(residual[0]), float(residual[1]), float(residual[2])),
        sampled=None if isinstance(setting.sampled, str) else setting.sampled,
    )
