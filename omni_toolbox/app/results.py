"""What the design pipeline returns: one record per simulated case, one for the whole run.

:mod:`omni_toolbox.app.pipeline` fills them and :mod:`omni_toolbox.app.report`
reads them; neither of the two imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from omni_toolbox import controllers
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

if TYPE_CHECKING:
    from derivation.checks import CheckReport
    from design.tune import Design
    from omni_toolbox.app.selection import DesignChoice
    from omni_toolbox.metrics import Metrics
    from omni_toolbox.sensing import EncoderSensing
    from omni_toolbox.simulate import Results

__all__ = [
    "EQUIVALENT_PID",
    "ISMC_RUN",
    "RUN_LABELS",
    "RUN_STYLES",
    "STA_RUN",
    "TUNED_PID",
    "PerturbedPlant",
    "PipelineResult",
    "SimulationCase",
]

Triple = tuple[float, float, float]

TUNED_PID: Final = controllers.BASELINE.name
"""The run of the tuned PID, the paper's baseline."""
ISMC_RUN: Final = controllers.ISMC.name
"""The run of the designed ISMC."""
EQUIVALENT_PID: Final = f"{controllers.BASELINE.name}_equivalent"
"""The run of a PID with the ISMC's equivalent gains (``design.analysis``)."""
STA_RUN: Final = controllers.STA.name
"""The run of the super-twisting law on the same design (its default gains)."""
RUN_LABELS: Final = {
    TUNED_PID: f"{controllers.BASELINE.label} (tuned)",
    ISMC_RUN: controllers.ISMC.label,
    EQUIVALENT_PID: f"{controllers.BASELINE.label} (ISMC-equivalent gains)",
    STA_RUN: f"{controllers.STA.label} (super-twisting)",
}
"""Every run of a case, in the order of the figures, tables and CSV files, with its name."""
RUN_STYLES: Final = {
    TUNED_PID: controllers.BASELINE.line_style,
    ISMC_RUN: controllers.ISMC.line_style,
    EQUIVALENT_PID: ":",
    STA_RUN: "-.",
}
"""The line style of each run (four runs, Matplotlib's four named styles)."""


@dataclass(frozen=True)
class SimulationCase:
    """One scenario, sensing and plant: the runs, their metrics and the files written.

    Per-run records are keyed like :attr:`runs`; per-axis values are in the
    order x, y, theta (m, m, rad).
    """

    scenario: str
    sensing: str
    plant: str
    """``"nominal"`` or ``"perturbed"`` (:class:`PerturbedPlant`)."""
    runs: dict[str, Results]
    """Keyed by the names of :data:`RUN_LABELS`: the tuned PID, the ISMC, the PID with the
    ISMC's equivalent gains and the super-twisting law."""
    metrics: dict[str, Metrics]
    overshoot: dict[str, Triple]
    """How far the error swings past zero against its initial sign."""
    initial_error: Triple
    """``|e(0)|``, the same for every run: the scenario's initial pose against the reference."""
    transient_end: Triple
    """Start of the "after the transient" window per axis, s: the PD design's 2 % settling time."""
    peak_after_transient: dict[str, Triple]
    """``max |e|`` over ``t >= transient_end``."""
    s_over_phi: Triple
    """The ISMC run's ``max |s| / Phi`` per axis (its certificate is ``<= 1``)."""
    figure: Path
    """Paths and errors in the layout of the paper's Figs. 4-7."""
    signals_figure: Path
    """Its companion: wheel voltages and ``s / Phi`` (``omni_toolbox.plotting.plot_signals``)."""
    csv: Path
    start: str = "step"
    """How the runs' reference starts: the paper's ``"step"`` or ``"shaped"`` (design.start)."""


@dataclass(frozen=True)
class PerturbedPlant:
    """The plant of the "perturbed" cases: a corner of the uncertainty box and a constant load."""

    robot: RobotParams
    """The true robot: the weakest corner (``UncertaintySpec.weakest_corner``)."""
    load: Triple
    """Constant world-frame load ``F_x`` (N), ``F_y`` (N), ``M`` (N m)."""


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
    derivation: CheckReport | None = None
    """The derive stage's checks with the equation each supports (``derivation.checks``)."""
    perturbed: PerturbedPlant | None = None
    encoder: EncoderSensing | None = None
    """The sensing of the ``"encoder"`` cases."""
    choice: DesignChoice | None = None
    """How the design was chosen (:mod:`omni_toolbox.app.selection`)."""
    paper_cases: list[SimulationCase] = field(default_factory=list)
    """The paper's design from its step start, when the design was chosen (reproduction)."""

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
