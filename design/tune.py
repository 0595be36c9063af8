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
:class:`~omni_toolbox.exceptions.SpecError` with a one-line message:

* a closed-loop bandwidth above :data:`MAX_BANDWIDTH_FRACTION` of the
  Nyquist frequency ``pi / T_s``;
* an unstable sampled closed loop (PD, PID or boundary layer);
* a sampled phase margin below :data:`MIN_PHASE_MARGIN_DEG` or gain margin
  below :data:`MIN_GAIN_MARGIN` (PD, PID, boundary layer); the boundary
  layer's gain margin must also exceed the largest input-gain ratio of the
  box, so that every plant in it keeps the linear layer stable;
* the sampled-data and error-bound conflict of :mod:`design.bounds`.

Velocity envelope
-----------------
With ``bound="layer"`` only the reference envelope enters (the error
velocity is inside the loop). With ``bound="voltage"``, ``delta`` depends
on the robot's velocity ``P_w'``. By default the envelope
is, per axis, the largest reference speed of the paper's scenarios (line and
circle, Section VI: 0.314 m/s on x and y, 0 on theta) plus the error
velocity that ``|s| <= Phi`` permits from rest on the reference
(:func:`design.bounds.error_gains`). ``Phi`` grows with ``delta``, so the two
are solved as a fixed point. It contracts when the layer is thin enough;
for the default robot at 1 kHz the theta allowance (14.5 rad/s) dwarfs the
reference (0 rad/s), because the yaw damping is the most uncertain term, and
below about 750 Hz it diverges (a SpecError). ``bound="layer"`` has no such
loop. A given ``velocity_envelope`` is used as it is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from design.analysis import LoopReport, TransientReport, analyse_loop, error_transient
from design.bounds import SwitchingBounds, error_gains, switching_bounds
from design.layer import LayerBound, layer_bound
from design.perturbation import PerturbationBound, perturbation_bound
from design.pid import pid_gains
from design.specs import PDSpec, PoleSpec, pd_gains
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import SpecError
from omni_toolbox.gains import DEFAULT_KAPPA, AxisGains, Gains
from omni_toolbox.model import has_symmetric_layout
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import SCENARIOS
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

MIN_PHASE_MARGIN_DEG = 30.0
"""Floor of every sampled phase margin, deg."""
MIN_GAIN_MARGIN = 2.0
"""Floor of every sampled gain margin, a factor (6 dB)."""
MAX_BANDWIDTH_FRACTION = 0.2
"""Largest closed-loop bandwidth as a fraction of the Nyquist frequency ``pi / T_s``."""
DEFAULT_MARGIN = 0.2
"""``rho = (1 + margin) delta + eta``: 20 % above the bound."""

_UNITS = ("m", "m", "rad")

BoundMethod = Literal["auto", "voltage", "layer"]
"""How ``delta`` is computed: over the voltage range (:mod:`design.perturbation`) or for
the linear boundary layer (:mod:`design.layer`)."""

DEFAULT_SPEC = PoleSpec(omega_n=10.0, zeta=1.0)
"""``omega_n = 10 rad/s``, ``zeta = 1``: the spec of ``Gains.default()``."""


@dataclass(frozen=True, slots=True)
class AxisDesign:
    """Everything designed and measured for one axis."""

    axis: str
    gains: AxisGains
    pd: LoopReport
    pid: LoopReport
    equivalent_pid: LoopReport
    """The ISMC inside its boundary layer, a PID (``AxisGains.equivalent_pid``)."""
    transient: TransientReport
    bounds: SwitchingBounds


@dataclass(frozen=True, slots=True)
class Design:
    """The result of :func:`tune`: the gains record and the report data."""

    gains: Gains
    axes: tuple[AxisDesign, AxisDesign, AxisDesign]
    perturbation: PerturbationBound
    envelope_source: str
    """How the velocity envelope was obtained (module docstring)."""
    bound_method: BoundMethod = "voltage"
    """Which analysis gave ``delta``: ``"voltage"`` or ``"layer"``."""
    layer: LayerBound | None = None
    """The boundary-layer analysis (:mod:`design.layer`) when ``bound_method == "layer"``."""

    def column(self, getter: Any) -> list[Any]:
        """``getter(axis_design)`` over the axes x, y, theta."""
        return [getter(axis) for axis in self.axes]


def reference_velocity_envelope(
    scenarios: Sequence[str] = ("line", "circle"), *, samples: int = 4001
) -> tuple[float, float, float]:
    """Largest ``|P_des'|`` per axis over the named scenarios (``omni_toolbox.scenarios``)."""
    return _reference_peaks(scenarios, samples, "velocity")


def reference_acceleration_envelope(
    scenarios: Sequence[str] = ("line", "circle"), *, samples: int = 4001
) -> tuple[float, float, float]:
    """Largest ``|P_des''|`` per axis over the named scenarios."""
    return _reference_peaks(scenarios, samples, "acceleration")


def _reference_peaks(
    scenarios: Sequence[str], samples: int, which: str
) -> tuple[float, float, float]:
    peaks = np.zeros(3)
    for name in scenarios:
        case = SCENARIOS[name]
        times = np.linspace(0.0, case.duration, samples)
        values = getattr(case.trajectory.evaluate(times), which)
        peaks = np.maximum(peaks, np.max(np.abs(values), axis=0))
    return (float(peaks[0]), float(peaks[1]), float(peaks[2]))


def _per_axis(spec: PDSpec | Sequence[PDSpec]) -> tuple[PDSpec, PDSpec, PDSpec]:
    if isinstance(spec, Sequence):
        if len(spec) != 3:
            raise SpecError(f"spec must be one spec or 3 (x, y, theta), got {len(spec)}")
        return (spec[0], spec[1], spec[2])
    return (spec, spec, spec)


def _check_loop(name: str, axis: str, report: LoopReport, sample_time: float) -> None:
    where = f"axis {axis}: {name} at T_s = {sample_time:g} s"
    if report.spectral_radius >= 1.0:
        raise SpecError(
            f"{where}: the sampled closed loop with one sample of delay is unstable "
            f"(|z| = {report.spectral_radius:.4g}); lower the bandwidth or raise the sample rate"
        )
    if report.phase_margin_discrete_deg < MIN_PHASE_MARGIN_DEG:
        # Say whether sampling is the cause or the continuous loop itself is too lightly damped.
        remedy = (
            "raise the damping (the continuous loop is below the floor already)"
            if report.phase_margin_deg < MIN_PHASE_MARGIN_DEG
            else "lower the bandwidth or raise the sample rate"
        )
        raise SpecError(
            f"{where}: sampled phase margin {report.phase_margin_discrete_deg:.3g} deg "
            f"(continuous {report.phase_margin_deg:.3g} deg) is below the floor "
            f"{MIN_PHASE_MARGIN_DEG:g} deg; {remedy}"
        )
    if report.gain_margin_discrete < MIN_GAIN_MARGIN:
        raise SpecError(
            f"{where}: sampled gain margin {report.gain_margin_discrete:.3g} is below the floor "
            f"{MIN_GAIN_MARGIN:g}; lower the bandwidth or raise the sample rate"
        )
    if report.gain_margin_lower_discrete > 1.0 / MIN_GAIN_MARGIN:
        raise SpecError(
            f"{where}: sampled gain-reduction margin {report.gain_margin_lower_discrete:.3g} is "
            f"above {1.0 / MIN_GAIN_MARGIN:g} (the loop goes unstable at half its gain); "
            "lower the integral gain"
        )


def _check_linear_loops(
    axis: str, kp: float, kd: float, sample_time: float, alpha: float
) -> tuple[LoopReport, LoopReport]:
    """Analyse and check the PD and the comparison PID loops; cached, so cheap to repeat."""
    pd_report = analyse_loop(kp, kd, 0.0, sample_time)
    _check_bandwidth(axis, pd_report, sample_time)
    _check_loop("PD", axis, pd_report, sample_time)
    kp_pid, ki_pid, kd_pid = pid_gains(kp, kd, alpha=alpha)
    pid_report = analyse_loop(kp_pid, kd_pid, ki_pid, sample_time)
    _check_loop("PID", axis, pid_report, sample_time)
    return pd_report, pid_report


def _check_layer(
    axis: str, layer: LoopReport, sample_time: float, ratios: tuple[float, float]
) -> None:
    _check_loop("ISMC boundary layer (equivalent PID)", axis, layer, sample_time)
    low_ratio, ratio = ratios
    if not layer.gain_margin_lower_discrete < low_ratio <= ratio < layer.gain_margin_discrete:
        raise SpecError(
            f"axis {axis}: the boundary layer's sampled gain margins "
            f"[{layer.gain_margin_lower_discrete:.3g}, {layer.gain_margin_discrete:.3g}] do not "
            f"cover the input-gain ratios [{low_ratio:.3g}, {ratio:.3g}] of the uncertainty box; "
            "use a smaller kappa, less uncertainty or a higher sample rate"
        )


def _check_bandwidth(axis: str, report: LoopReport, sample_time: float) -> None:
    nyquist = math.pi / sample_time
    if report.bandwidth > MAX_BANDWIDTH_FRACTION * nyquist:
        raise SpecError(
            f"axis {axis}: closed-loop bandwidth {report.bandwidth:.4g} rad/s is above "
            f"{MAX_BANDWIDTH_FRACTION:g} of the Nyquist frequency {nyquist:.4g} rad/s at "
            f"T_s = {sample_time:g} s; lower the bandwidth or raise the sample rate"
        )


class _EnvelopeDivergesError(SpecError):
    """The voltage bound's velocity fixed point does not converge (module docstring)."""


def _envelope(
    robot: RobotParams,
    uncertainty: UncertaintySpec,
    pd: Sequence[tuple[float, float]],
    *,
    reference: tuple[float, float, float],
    voltage: float | None,
    layer_time: float,
    margin: float,
    eta: float,
) -> PerturbationBound:
    """Fixed point of envelope = reference + (error velocity allowed by Phi); module docstring."""
    rate_gains = np.array([error_gains(kp, kd)[1] for kp, kd in pd])
    allowance = growth = np.zeros(3)
    for _ in range(100):
        total = np.asarray(reference) + allowance
        envelope = (float(total[0]), float(total[1]), float(total[2]))
        bound = perturbation_bound(
            robot,
            uncertainty,
            velocity_envelope=envelope,
            voltage=voltage,
        )
        phi = layer_time * ((1.0 + margin) * np.asarray(bound.delta) + eta)  # T_s rho / kappa
        new = rate_gains * phi
        if np.allclose(new, allowance, rtol=1e-9, atol=1e-12):
            return bound
        growth, allowance = new - allowance, new
    growing = ", ".join(AXES[i] for i in np.flatnonzero(growth > 1e-9 * (1.0 + allowance)))
    raise _EnvelopeDivergesError(
        f"axis {growing or 'theta'}: the velocity envelope diverges (the error velocity that Phi "
        "permits raises delta, which raises Phi); raise the sample rate, reduce the uncertainty "
        "or give the envelope explicitly (--velocity-envelope X,Y,THETA)"
    )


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
        _check_linear_loops(axis, kp, kd, sample_time, alpha)
    if voltage is not None and not (math.isfinite(voltage) and voltage > 0.0):
        raise SpecError(f"voltage must be a finite number > 0 V, got {voltage!r}")
    if bound not in ("auto", "voltage", "layer"):
        raise SpecError(f"bound must be 'auto', 'voltage' or 'layer', got {bound!r}")
    layer = None
    perturbation: PerturbationBound | None = None
    source = "given"
    if bound in ("auto", "voltage") and velocity_envelope is None:
        try:
            perturbation = _envelope(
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
        except _EnvelopeDivergesError:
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
    spec_record = _spec_record(
        specs, sample_time, alpha, kappa, margin, eta, error_bound, perturbation, delta, bound
    )
    gains = Gains(
        sample_time=sample_time,
        axes=tuple(a.gains for a in axes),  # type: ignore[arg-type]
        robot=robot,
        spec=spec_record,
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
    pd_report, pid_report = _check_linear_loops(axis, kp, kd, sample_time, alpha)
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
        _check_layer(axis, layer, sample_time, gain_ratios)
    return AxisDesign(
        axis=axis,
        gains=gains,
        pd=pd_report,
        pid=pid_report,
        equivalent_pid=layer,
        transient=error_transient(kp, kd, sample_time),
        bounds=bounds,
    )


def _spec_record(
    specs: tuple[PDSpec, PDSpec, PDSpec],
    sample_time: float,
    alpha: float,
    kappa: float,
    margin: float,
    eta: float,
    error_bound: tuple[float, float, float] | None,
    bound: PerturbationBound,
    delta: tuple[float, float, float],
    method: BoundMethod,
) -> dict[str, Any]:
    record: dict[str, Any] = (
        dict(specs[0].to_dict())
        if specs[0] == specs[1] == specs[2]
        else {
            "method": "per_axis",
            **{
                f"{axis}_{k}": v
                for axis, s in zip(AXES, specs, strict=True)
                for k, v in s.to_dict().items()
            },
        }
    )
    record.update(
        sample_time=sample_time,
        alpha=alpha,
        kappa=kappa,
        margin=margin,
        eta=eta,
        bound=method,
        delta=list(delta),
        velocity_envelope=list(bound.velocity_envelope),
        voltage=bound.voltage,
    )
    if error_bound is not None:
        record["error_bound"] = list(error_bound)
    return record
