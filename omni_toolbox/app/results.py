"""What the design pipeline returns: one record per simulated case, one for the whole run.

:mod:`omni_toolbox.app.pipeline` fills them and :mod:`omni_toolbox.app.report`
reads them; neither of the two imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

if TYPE_CHECKING:
    from design.tune import Design
    from omni_toolbox.metrics import Metrics
    from omni_toolbox.simulate import Results

__all__ = ["PipelineResult", "SimulationCase"]


@dataclass(frozen=True)
class SimulationCase:
    """One scenario, sensing and plant: the runs, their metrics and the files written."""

    scenario: str
    sensing: str
    plant: str
    """``"nominal"`` or ``"perturbed"`` (module docstring)."""
    runs: dict[str, Results]
    """``"pid"``, ``"ismc"`` and (ideal sensing) ``"pid_equivalent"``."""
    metrics: dict[str, Metrics]
    overshoot: dict[str, tuple[float, float, float]]
    """Per run, per axis: how far the error swings past zero against its initial sign (m, rad)."""
    s_over_phi: tuple[float, float, float]
    """The ISMC run's ``max |s| / Phi`` per axis (its certificate is ``<= 1``, section 2)."""
    figure: Path
    csv: Path


@dataclass(frozen=True)
class PipelineResult:
    """Everything the pipeline produced; files are under ``out_dir``."""

    out_dir: Path
    robot: RobotParams
    design: Design
    derivation_checks: list[tuple[str, bool, str]]
    """``(label, passed, detail)`` per check of the derive stage."""
    cases: list[SimulationCase]
    exports: list[Any]
    """One verification report per exported controller."""
    stage_seconds: dict[str, float] = field(default_factory=dict)
    report: Path | None = None

    @property
    def gains(self) -> Gains:
        """The designed gains (also in ``out_dir/gains.toml``)."""
        return self.design.gains

    @property
    def passed(self) -> bool:
        """True when every check passed (derivation, C verification)."""
        return all(ok for _, ok, _ in self.derivation_checks) and all(
            bool(getattr(report, "passed", True)) for report in self.exports
        )
