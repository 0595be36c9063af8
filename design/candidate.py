"""One bound of ``delta`` carried through the design: switching gains, loops and certificate.

:func:`design.tune.tune` builds a :class:`Setting` (what every bound shares:
robot, box, PD gains, the sampled design scenarios) and asks for a
:class:`Candidate` per bound it tries: :func:`voltage_candidate`
(:mod:`design.perturbation`, velocity envelope of :mod:`design.envelope`) or
:func:`layer_candidate` (:mod:`design.layer`, with the initial errors of the
design scenarios). Each candidate is designed on every axis
(:func:`design.axes.design_axis`) and certified (:mod:`design.certificate`).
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
from design.transient import ScenarioSamples, error_envelope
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

    @property
    def names(self) -> tuple[str, ...]:
        """The design scenarios' names."""
        return tuple(case.scenario.name for case in self.cases)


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
    return _finish(
        setting, "voltage", bound.delta, bound, None, source, refusal=_sampled_transient(setting)
    )


def _sampled_transient(setting: Setting) -> str | None:
    """Why the voltage bound cannot certify these design scenarios, or None.

    The sampled surface picks up, besides the response to ``d``, a term of about
    ``(T_s / 2) K_d U`` from the PD transient of the initial error (one sample of delay
    and the hold), which is not proportional to ``delta``. The layer bound carries it
    (``LayerBound.transient``); the voltage bound's ``delta`` does not, so measured
    ``|s|`` exceeded ``Phi`` up to 40-fold on tiny boxes. Until that term is part of the
    voltage bound, it certifies only scenarios that start without error.
    """
    started = [
        case.scenario.name
        for case in setting.cases
        if np.any(case.error != 0.0) or np.any(case.rate != 0.0)
    ]
    if not started:
        return None
    return (
        f"{', '.join(started)} start(s) with an error, and the voltage bound does not cover "
        "the sampled transient it excites in s (|s| may exceed Phi); use the layer bound"
    )


def layer_candidate(setting: Setting) -> Candidate:
    """``delta`` for the linear boundary layer, initial errors included (:mod:`design.layer`)."""
    velocity = setting.velocity_envelope or samples_peaks(setting.cases, "velocity")
    acceleration = setting.acceleration_envelope or samples_peaks(setting.cases, "acceleration")
    layer = layer_bound(
        setting.robot,
        setting.uncertainty,
        setting.pd,
        sample_time=setting.sample_time,
        kappa=setting.kappa,
        velocity_envelope=velocity,
        acceleration_envelope=acceleration,
        initial=[(case.error, case.rate) for case in setting.cases],
    )
    # The voltage-range figures over the same reference envelope, for comparison only.
    bound = perturbation_bound(
        setting.robot, setting.uncertainty, velocity_envelope=velocity, voltage=setting.voltage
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
    *,
    refusal: str | None = None,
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
    need = voltage_need(setting.robot, cases, kp=kp, kd=kd, rho=rho)
    certificate = certify(
        setting.robot,
        need,
        scenarios=setting.names,
        bound=name,
        # Only the voltage bound sizes delta for |u| <= V: the need must stay within it.
        voltage=setting.voltage if name == "voltage" else None,
        refusal=refusal,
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
