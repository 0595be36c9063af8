"""What :func:`design.tune.tune` returns: :class:`Design`, per axis :class:`AxisDesign`.

Also :func:`spec_record`, the flat ``[spec]`` table of the gains file that
records how the gains were designed (provenance).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from design.analysis import LoopReport, TransientReport
from design.bounds import SwitchingBounds
from design.certificate import Certificate
from design.layer import LayerBound
from design.perturbation import PerturbationBound
from design.sampled import SampledBound
from design.specs import PDSpec
from omni_toolbox.conventions import AXES
from omni_toolbox.gains import AxisGains, Gains

__all__ = ["AxisDesign", "BoundMethod", "Design", "spec_record"]

BoundMethod = Literal["auto", "voltage", "layer"]
"""How ``delta`` is computed: over the voltage range (:mod:`design.perturbation`) or for
the linear boundary layer (:mod:`design.layer`)."""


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
    """The result of :func:`design.tune.tune`: the gains record and the report data.

    Attributes
    ----------
    gains : Gains
        What ``tune --out`` writes; ``gains.certified`` and ``gains.certificate`` repeat
        :attr:`certificate`.
    axes : tuple of 3 AxisDesign
        Per axis x, y, theta.
    perturbation : PerturbationBound
        The voltage-range bound of ``delta`` (:mod:`design.perturbation`). When
        ``bound_method == "layer"`` it is evaluated on the reference envelope, for
        comparison only: it is not what ``rho`` was sized from.
    envelope_source : str
        How the velocity envelope was obtained (:mod:`design.envelope`).
    bound_method : {"voltage", "layer"}
        Which analysis gave ``delta`` (the ``bound_used`` of the JSON).
    layer : LayerBound or None
        The boundary-layer analysis (:mod:`design.layer`) when ``bound_method == "layer"``.
    certificate : Certificate or None
        Whether ``|s| <= Phi`` and the error bound hold on the design scenarios
        (:mod:`design.certificate`): the worst-case voltage per wheel against the
        limit, the authority and demand per axis, and a one-line reason. None only
        for a Design built by hand.
    bound_reason : str
        Why ``bound_method`` was used: the option given, or what ``auto`` tried.
    rejected : tuple of (str, str)
        The bounds ``auto`` tried and did not use, each with the one-line reason.
    scenarios : tuple of str
        Names of the design scenarios (reference and initial pose) everything is for.
    start : {"step", "shaped"}
        How the design scenarios start (:mod:`design.start`).
    join_times : tuple of float
        With the shaped start, each scenario's join time, s; () for the step start.
    initial_error : tuple of 3 float
        Largest ``|e(0)|`` over the design scenarios, m, m, rad.
    steady_residual : tuple of 3 float
        Largest ``|e_0|`` of the PD transient from the initial error left in the last
        second of a design scenario (:func:`design.transient.steady_residual`), m, m, rad.
    sampled : SampledBound or None
        The sampled-data proof (:mod:`design.sampled`): bounds of ``|s_k|``, ``|e|`` and the
        voltages for every plant of the box, *provided the law stays linear* (no wheel
        saturates, ``|s_k| <= Phi``): proven only when :attr:`certified`. None where the
        proof does not apply (the reason is in the certificate).
    """

    gains: Gains
    axes: tuple[AxisDesign, AxisDesign, AxisDesign]
    perturbation: PerturbationBound
    envelope_source: str
    bound_method: BoundMethod = "voltage"
    layer: LayerBound | None = None
    certificate: Certificate | None = None
    bound_reason: str = ""
    rejected: tuple[tuple[str, str], ...] = ()
    scenarios: tuple[str, ...] = ()
    start: str = "step"
    join_times: tuple[float, ...] = ()
    initial_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    steady_residual: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sampled: SampledBound | None = None

    @property
    def steady_error_bound(self) -> tuple[float, float, float] | None:
        """The proven bound of ``|e|`` over the last second (:mod:`design.sampled`), m, rad.

        None unless the design is certified: the proof's bounds assume a law that stays
        linear (no wheel saturated, ``|s_k| <= Phi``), which only the certificate shows.
        """
        return self.sampled.steady_error if self.certified and self.sampled else None

    @property
    def certified(self) -> bool:
        """True when the certificate holds (no wheel needs more than the voltage limit)."""
        return self.certificate is not None and self.certificate.certified

    @property
    def bound_used(self) -> str:
        """``"voltage"`` or ``"layer"``: the bound ``rho`` was sized from."""
        return str(self.bound_method)

    def column(self, getter: Any) -> list[Any]:
        """``getter(axis_design)`` over the axes x, y, theta."""
        return [getter(axis) for axis in self.axes]


def spec_record(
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
    *,
    scenarios: Sequence[str] = (),
    joins: Sequence[float] = (),
) -> dict[str, Any]:
    """The ``[spec]`` table: the spec, the options, ``delta`` and what it covers."""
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
    if scenarios:
        record["scenarios"] = list(scenarios)
    # The start the certificate covers; simulate --start shaped replays these join times.
    record["start"] = "shaped" if joins else "step"
    if joins:
        record["join_time"] = [float(t) for t in joins]
    if error_bound is not None:
        record["error_bound"] = list(error_bound)
    return record
