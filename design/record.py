"""What :func:`design.tune.tune` returns: :class:`Design`, per axis :class:`AxisDesign`.

Also :func:`spec_record`, the flat ``[spec]`` table of the gains file that
records how the gains were designed (provenance).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from design.analysis import LoopReport, TransientReport
from design.bounds import SwitchingBounds
from design.layer import LayerBound
from design.perturbation import PerturbationBound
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
    """The result of :func:`tune`: the gains record and the report data."""

    gains: Gains
    axes: tuple[AxisDesign, AxisDesign, AxisDesign]
    perturbation: PerturbationBound
    envelope_source: str
    """How the velocity envelope was obtained (:mod:`design.envelope`)."""
    bound_method: BoundMethod = "voltage"
    """Which analysis gave ``delta``: ``"voltage"`` or ``"layer"``."""
    layer: LayerBound | None = None
    """The boundary-layer analysis (:mod:`design.layer`) when ``bound_method == "layer"``."""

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
