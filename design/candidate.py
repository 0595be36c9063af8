"""One bound of ``delta`` carried through the design: switching gains, loops and certificate.

:func:`design.tune.tune` builds a :class:`Setting` (what every bound shares:
robot, box, PD gains, the sampled design scenarios) and asks for a
:class:`Candidate` per bound it tries: :func:`voltage_candidate`
(:mod:`design.perturbation`, velocity envelope of :mod:`design.envelope`) or
:func:`layer_candidate` (:mod:`design.layer`). Each candidate is designed on every
axis (:func:`design.axes.design_axis`) and certified (:mod:`design.certificate`) by
the one proof both share, :mod:`design.sampled`: it bounds ``|s_k|``, the error and
every wheel's voltage for every plant of the box, whatever ``Phi`` is, as long as the
law stays linear; a candidate is certified when its ``Phi`` is at least that bound of
``|s_k|`` on every axis and no wheel needs more than its limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.axes import design_axis
from design.bounds import error_gains
from design.certificate import Certificate, VoltageNeed, certify, voltage_need
from design.envelope import samples_peaks, transient_velocity_envelope, velocity_fixed_point
from design.layer import LayerBound, layer_bound
from design.perturbation import PerturbationBound, perturbation_bound
from design.record import AxisDesign
from design.sampled import SampledBound
from design.transient import ScenarioSamples, error_envelope
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import SpecError
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = ["Candidate", "Setting", "layer_candidate", "voltage_candidate"]


@dataclass(frozen=True, slots=True, eq=False)
class Setting:
    """What every bound of one design shares (the options of :func:`design.tune.tune`)."""

    robot: RobotParams
    uncertainty: UncertaintySpec
    pd: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    cases: tuple[ScenarioSamples, ...]
    sample_time: float
    alpha: float
    kappa: float
    margin: float
    eta: float
    targets: tuple[float | None, float | None, float | None]
    velocity_envelope: tuple[float, float, float] | None
    acceleration_envelope: tuple[float, float, float] | None
    voltage: float | None
    sampled: SampledBound | str = "not computed"
    """The proof of :mod:`design.sampled`, or why it does not apply (one line)."""

    @property
    def names(self) -> tuple[str, ...]:
        """The design scenarios' names."""
        return tuple(case.scenario.name for case in self.cases)

    @property
    def joins(self) -> tuple[float, ...]:
        """The join time of each design scenario with a shaped start (s); () for the step."""
        found = [getattr(case.scenario.trajectory, "join_time", None) for case in self.cases]
        return tuple(float(t) for t in found if t is not None)

    @property
    def start(self) -> str:
        """How the design scenarios start: ``"step"`` (the paper's) or ``"shaped"``."""
        return "shaped" if self.joins else "step"


@dataclass(frozen=True, slots=True)
class Candidate:
    """One bound designed on every axis and certified."""

    bound: str
    """``"voltage"`` or ``"layer"``."""
    delta: tuple[float, float, float]
    perturbation: PerturbationBound
    layer: LayerBound | None
    source: str
    """How the velocity envelope was obtained."""
    axes: tuple[AxisDesign, AxisDesign, AxisDesign]
    need: VoltageNeed
    certificate: Certificate


def voltage_candidate(setting: Setting) -> Candidate:
    """``delta`` over the voltage range (:mod:`design.perturbation`)."""
    if setting.velocity_envelope is not None:
        bound = perturbation_bound(
            setting.robot,
            setting.uncertainty,
            velocity_envelope=setting.velocity_envelope,
            voltage=setting.voltage,
        )
        source = "given"
    else:
        bound = velocity_fixed_point(
            setting.robot,
            setting.uncertainty,
            setting.pd,
            reference=transient_velocity_envelope(setting.cases, setting.pd),
            voltage=setting.voltage,
            layer_time=setting.sample_time / setting.kappa,
            margin=setting.margin,
            eta=setting.eta,
        )
        source = (
            f"{'+'.join(setting.names)}: reference speed with the initial transient + error "
            "velocity allowed by Phi"
        )
    return _finish(setting, "voltage", bound.delta, bound, None, source)


def layer_candidate(setting: Setting) -> Candidate:
    """``delta`` for the linear boundary layer, initial errors included (:mod:`design.layer`)."""
    if isinstance(setting.sampled, str):
        raise SpecError(setting.sampled)
    velocity = setting.velocity_envelope or samples_peaks(setting.cases, "velocity")
    # The voltage-range figures over the reference envelope, for comparison only.
    bound = perturbation_bound(
        setting.robot, setting.uncertainty, velocity_envelope=velocity, voltage=setting.voltage
    )
    layer = layer_bound(
        setting.sampled,
        setting.pd,
        sample_time=setting.sample_time,
        kappa=setting.kappa,
        input_gain_ratio=bound.input_gain_ratio,
    )
    source = "given" if setting.velocity_envelope else f"{'+'.join(setting.names)}: reference speed"
    return _finish(setting, "layer", layer.delta, bound, layer, source)


def _finish(
    setting: Setting,
    name: str,
    delta: tuple[float, float, float],
    bound: PerturbationBound,
    layer: LayerBound | None,
    source: str,
) -> Candidate:
    axes = tuple(
        design_axis(
            index,
            setting.pd[index],
            delta[index],
            bound.input_gain_ratio,
            sample_time=setting.sample_time,
            alpha=setting.alpha,
            kappa=setting.kappa,
            margin=setting.margin,
            eta=setting.eta,
            target=setting.targets[index],
        )
        for index in range(3)
    )
    phi = np.array([a.gains.phi for a in axes])
    sampled = setting.sampled
    refusal: str | None
    if isinstance(sampled, str):
        need, refusal = _envelope_need(setting, axes), sampled
    else:
        need, refusal = sampled.need, _layer_too_thin(phi, sampled) or _misses(setting, sampled)
    certificate = certify(
        setting.robot,
        need,
        scenarios=setting.names,
        joins=setting.joins,
        bound=name,
        # Only the voltage bound sizes delta for |u| <= V: the need must stay within it.
        voltage=setting.voltage if name == "voltage" else None,
        refusal=refusal,
        sampled=None if isinstance(sampled, str) else sampled,
    )
    return Candidate(
        bound=name,
        delta=delta,
        perturbation=bound,
        layer=layer,
        source=source,
        axes=axes,  # type: ignore[arg-type]
        need=need,
        certificate=certificate,
    )


def _layer_too_thin(phi: np.ndarray, sampled: SampledBound) -> str | None:
    """Why ``Phi`` does not hold the proven ``|s_k|`` (so the law may leave the layer), or None."""
    thin = [i for i in range(3) if phi[i] < sampled.surface[i]]
    if not thin:
        return None
    i = thin[0]
    return (
        f"Phi = {phi[i]:.4g} on axis {AXES[i]} is below the proven bound {sampled.surface[i]:.4g} "
        "of |s_k| (the law may leave its boundary layer); use the layer bound"
    )


def _misses(setting: Setting, sampled: SampledBound) -> str | None:
    """Why the proven steady error misses a target of ``error_bound``, or None."""
    for i, target in enumerate(setting.targets):
        if target is not None and sampled.steady_error[i] > target:
            return (
                f"the proven bound of |e| in the last second on axis {AXES[i]}, "
                f"{sampled.steady_error[i]:.4g}, is above the target {target:g} (--error-bound)"
            )
    return None


def _envelope_need(setting: Setting, axes: tuple[AxisDesign, ...]) -> VoltageNeed:
    """The envelope estimate of the voltage need, shown when the sampled proof does not apply."""
    kp = np.array([a.gains.kp for a in axes])
    kd = np.array([a.gains.kd for a in axes])
    rho = np.array([a.gains.rho for a in axes])
    phi = np.array([a.gains.phi for a in axes])
    gains = [error_gains(float(p), float(d)) for p, d in zip(kp, kd, strict=True)]
    to_error = np.array([g[0] for g in gains])
    to_rate = np.array([g[1] for g in gains])
    cases = [
        (case, *error_envelope(case, kp, kd, phi, (to_error, to_rate))) for case in setting.cases
    ]
    return voltage_need(setting.robot, cases, kp=kp, kd=kd, rho=rho)
