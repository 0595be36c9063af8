"""The whole gain design: :func:`tune` returns a :class:`Design` holding the Gains and the report.

Steps per axis (order ``conventions.AXES``):

1. PD gains ``(K_p, K_d)`` of eq. (47) from the spec (:mod:`design.specs`);
2. the PID of eq. (36) at the same bandwidth (:mod:`design.pid`);
3. ``delta`` from the uncertainty box, then ``rho`` and ``Phi``
   (:mod:`design.bounds`). ``bound="voltage"`` bounds ``|d|`` over the whole
   voltage range (:mod:`design.perturbation`); ``bound="layer"`` takes the
   ``U``- and ``e'``-dependent part of ``d`` into the linear boundary-layer
   loop and bounds the rest (:mod:`design.layer`), much tighter, for
   symmetric three-wheel robots. The layer bound assumes the loop stays
   linear (no voltage saturation) and starts on the reference; the voltage
   bound holds under saturation too, but is conservative (for the default
   robot: a theta error bound of 0.47 rad against the layer's 8.6 mrad) and
   for stiffer robots its velocity fixed point (below) may not converge.
   ``bound="auto"`` (the default) takes ``"voltage"``, and ``"layer"`` only
   where that fixed point diverges on a symmetric three-wheel robot;
4. the loops analysed by python-control (:mod:`design.analysis`): the PD, the
   PID and the ISMC inside its boundary layer (``AxisGains.equivalent_pid``),
   each in continuous time and sampled with one sample of delay.

A spec the sample rate cannot honour raises
:class:`~omni_toolbox.exceptions.SpecError` with a one-line message: the
loop checks of :mod:`design.loop_checks`, and the sampled-data and
error-bound conflict of :mod:`design.bounds`. The velocity envelope that
``delta`` covers is described in :mod:`design.envelope`.

Modules: this one runs the steps; :mod:`design.record` holds what it
returns (:class:`Design`); :mod:`design.envelope` the envelopes;
:mod:`design.loop_checks` the acceptance checks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from design.analysis import analyse_loop, error_transient
from design.bounds import switching_bounds
from design.envelope import (
    EnvelopeDivergesError,
    reference_acceleration_envelope,
    reference_velocity_envelope,
    velocity_fixed_point,
)
from design.layer import layer_bound
from design.loop_checks import (
    MAX_BANDWIDTH_FRACTION,
    MIN_GAIN_MARGIN,
    MIN_PHASE_MARGIN_DEG,
    check_layer,
    check_linear_loops,
)
from design.perturbation import PerturbationBound, perturbation_bound
from design.pid import pid_gains
from design.record import AxisDesign, BoundMethod, Design, spec_record
from design.specs import PDSpec, PoleSpec, pd_gains
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import SpecError
from omni_toolbox.gains import DEFAULT_KAPPA, AxisGains, Gains
from omni_toolbox.model import has_symmetric_layout
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_SPEC",
    "MAX_BANDWIDTH_FRACTION",
    "MIN_GAIN_MARGIN",
    "MIN_PHASE_MARGIN_DEG",
    "AxisDesign",
    "BoundMethod",
    "Design",
    "reference_acceleration_envelope",
    "reference_velocity_envelope",
    "tune",
]

DEFAULT_MARGIN = 0.2
"""``rho = (1 + margin) delta + eta``: 20 % above the bound."""

_UNITS = ("m", "m", "rad")

DEFAULT_SPEC = PoleSpec(omega_n=10.0, zeta=1.0)
"""``omega_n = 10 rad/s``, ``zeta = 1``: the spec of ``Gains.default()``."""


def _per_axis(spec: PDSpec | Sequence[PDSpec]) -> tuple[PDSpec, PDSpec, PDSpec]:
    if isinstance(spec, Sequence):
        if len(spec) != 3:
            raise SpecError(f"spec must be one spec or 3 (x, y, theta), got {len(spec)}")
        return (spec[0], spec[1], spec[2])
    return (spec, spec, spec)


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
) -> Design:
    """Design PD, PID and switching gains for every axis (module docstring).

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
        Target ultimate bounds of ``|e|``, m, m, rad; None: no target.
    velocity_envelope : tuple of 3 float, optional
        Bound of ``|P_w'|``, m/s, m/s, rad/s; default: module docstring.
    voltage : float, optional
        Voltage range ``|u_k| <= V`` that ``delta`` covers; default the robot's limit.
    bound : {"auto", "voltage", "layer"}
        ``"voltage"``: ``delta`` bounds ``|d|`` over the voltage range
        (:mod:`design.perturbation`). ``"layer"``: the tighter bound for the
        linear boundary layer (:mod:`design.layer`; symmetric three-wheel robots).
        ``"auto"`` (default): ``"voltage"``, or ``"layer"`` where the voltage
        bound's velocity fixed point diverges on a symmetric three-wheel robot.
    acceleration_envelope : tuple of 3 float, optional
        Bound of ``|P_des''|`` for ``bound="layer"``, m/s^2, rad/s^2; default
        the paper scenarios'.

    Raises
    ------
    SpecError
        If the sample rate cannot honour the spec (module docstring).
    """
    robot = RobotParams.default() if robot is None else robot
    uncertainty = UncertaintySpec.default() if uncertainty is None else uncertainty
    _check_options(sample_time, alpha, kappa, margin, eta, error_bound)
    specs = _per_axis(spec)
    pd = [pd_gains(s) for s in specs]
    for axis, (kp, kd) in zip(AXES, pd, strict=True):
        # The linear loops first: a spec the sample rate cannot honour is the likelier fault.
        check_linear_loops(axis, kp, kd, sample_time, alpha)
    if voltage is not None and not (math.isfinite(voltage) and voltage > 0.0):
        raise SpecError(f"voltage must be a finite number > 0 V, got {voltage!r}")
    if bound not in ("auto", "voltage", "layer"):
        raise SpecError(f"bound must be 'auto', 'voltage' or 'layer', got {bound!r}")
    layer = None
    perturbation: PerturbationBound | None = None
    source = "given"
    if bound in ("auto", "voltage") and velocity_envelope is None:
        try:
            perturbation = velocity_fixed_point(
                robot,
                uncertainty,
                pd,
                reference=reference_velocity_envelope(),
                voltage=voltage,
                layer_time=sample_time / kappa,
                margin=margin,
                eta=eta,
            )
            bound, source = (
                "voltage",
                "paper scenarios line+circle reference speed + error velocity allowed by Phi",
            )
        except EnvelopeDivergesError:
            # auto: the voltage bound holds even under saturation, so it comes first;
            # where its fixed point diverges the boundary-layer bound is the fallback.
            if bound == "voltage" or not has_symmetric_layout(robot):
                raise
            bound = "layer"
            source = "paper scenarios line+circle reference (the voltage bound diverged)"
    elif bound in ("auto", "voltage") and velocity_envelope is not None:
        perturbation = perturbation_bound(
            robot, uncertainty, velocity_envelope=velocity_envelope, voltage=voltage
        )
        bound = "voltage"
    if bound == "layer":
        envelope = velocity_envelope or reference_velocity_envelope()
        layer = layer_bound(
            robot,
            uncertainty,
            (pd[0], pd[1], pd[2]),
            sample_time=sample_time,
            kappa=kappa,
            velocity_envelope=envelope,
            acceleration_envelope=acceleration_envelope or reference_acceleration_envelope(),
        )
        # The voltage-range figures, for comparison, over the same reference envelope.
        perturbation = perturbation_bound(
            robot, uncertainty, velocity_envelope=envelope, voltage=voltage
        )
        delta = layer.delta
        if velocity_envelope is None and source == "given":
            source = "paper scenarios line+circle reference"
    else:
        assert perturbation is not None
        delta = perturbation.delta
    axes = tuple(
        _design_axis(
            index,
            pd[index],
            delta[index],
            perturbation.input_gain_ratio,
            sample_time=sample_time,
            alpha=alpha,
            kappa=kappa,
            margin=margin,
            eta=eta,
            target=None if error_bound is None else error_bound[index],
        )
        for index in range(3)
    )
    record = spec_record(
        specs, sample_time, alpha, kappa, margin, eta, error_bound, perturbation, delta, bound
    )
    gains = Gains(
        sample_time=sample_time,
        axes=tuple(a.gains for a in axes),  # type: ignore[arg-type]
        robot=robot,
        spec=record,
        uncertainty=uncertainty.to_dict(),
    )
    return Design(
        gains=gains,
        axes=axes,  # type: ignore[arg-type]
        perturbation=perturbation,
        envelope_source=source,
        bound_method=bound,
        layer=layer,
    )


def _check_options(
    sample_time: float,
    alpha: float,
    kappa: float,
    margin: float,
    eta: float,
    error_bound: tuple[float, float, float] | None,
) -> None:
    checks = [
        ("sample_time", sample_time, sample_time > 0.0, "> 0 s"),
        ("alpha", alpha, alpha > 0.0, "> 0"),
        ("kappa", kappa, 0.0 < kappa < 1.0, "in (0, 1)"),
        ("margin", margin, margin >= 0.0, ">= 0"),
        ("eta", eta, eta >= 0.0, ">= 0"),
    ]
    for name, value, ok, expected in checks:
        if not (math.isfinite(value) and ok):
            raise SpecError(f"{name} must be a finite number {expected}, got {value!r}")
    if error_bound is not None and (
        len(error_bound) != 3 or not all(math.isfinite(b) and b > 0.0 for b in error_bound)
    ):
        raise SpecError(
            f"error_bound must be 3 finite numbers > 0 (m, m, rad), got {error_bound!r}"
        )


def _design_axis(
    index: int,
    pd: tuple[float, float],
    delta: float,
    gain_ratios: tuple[float, float],
    *,
    sample_time: float,
    alpha: float,
    kappa: float,
    margin: float,
    eta: float,
    target: float | None,
) -> AxisDesign:
    axis = AXES[index]
    kp, kd = pd
    pd_report, pid_report = check_linear_loops(axis, kp, kd, sample_time, alpha)
    kp_pid, ki_pid, kd_pid = pid_gains(kp, kd, alpha=alpha)
    bounds = switching_bounds(
        delta,
        axis=axis,
        unit=_UNITS[index],
        kp=kp,
        kd=kd,
        sample_time=sample_time,
        kappa=kappa,
        margin=margin,
        eta=eta,
        gain_ratio=gain_ratios[1],
        target_error=target,
    )
    gains = AxisGains(
        kp=kp,
        kd=kd,
        rho=bounds.rho,
        phi=bounds.phi,
        kp_pid=kp_pid,
        ki_pid=ki_pid,
        kd_pid=kd_pid,
    )
    if gains.rho == 0.0:
        # No uncertainty, no switching: the ISMC is the PD of eq. (47) (Phi = 0 is unused).
        layer = pd_report
    else:
        eq_kp, eq_ki, eq_kd = gains.equivalent_pid
        layer = analyse_loop(eq_kp, eq_kd, eq_ki, sample_time)
        check_layer(axis, layer, sample_time, gain_ratios)
    return AxisDesign(
        axis=axis,
        gains=gains,
        pd=pd_report,
        pid=pid_report,
        equivalent_pid=layer,
        transient=error_transient(kp, kd, sample_time),
        bounds=bounds,
    )
