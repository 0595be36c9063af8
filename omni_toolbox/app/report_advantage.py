"""The section of ``report.md`` on where ISMC's advantage over the tuned PID comes from.

Per metric and axis, how much of the improvement a PID with ISMC's equivalent gains
already has (:mod:`omni_toolbox.app.comparison`); :mod:`omni_toolbox.app.report`
assembles it with the other sections.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from typing import TYPE_CHECKING

from omni_toolbox.app.comparison import (
    MATERIAL_IMPROVEMENT,
    Comparison,
    compare,
    pose_resolution,
)
from omni_toolbox.app.markdown import table
from omni_toolbox.app.report_sections import certificate_lines
from omni_toolbox.app.results import EQUIVALENT_PID, ISMC_RUN, STA_RUN, TUNED_PID
from omni_toolbox.conventions import AXES

if TYPE_CHECKING:
    from omni_toolbox.app.results import PipelineResult, SimulationCase

__all__ = ["advantage_section"]


_ADVANTAGE_METRICS: tuple[tuple[str, str, str], ...] = (
    ("overshoot", "overshoot", "pose"),
    ("peak after the transient", "peak_after_transient", "pose"),
    ("settling time", "settling_time", "time"),
    ("steady error", "steady_state_error", "pose"),
    ("IAE", "iae", "integral"),
)


def _values(case: SimulationCase, name: str) -> dict[str, Sequence[float]]:
    if name == "overshoot":
        return dict(case.overshoot)
    if name == "peak_after_transient":
        return dict(case.peak_after_transient)
    return {label: getattr(m, name) for label, m in case.metrics.items()}


def _resolution(result: PipelineResult, case: SimulationCase, kind: str, axis: int) -> float:
    """The smallest difference of a metric that counts (:mod:`omni_toolbox.app.comparison`)."""
    run = case.runs[ISMC_RUN]
    if kind == "time":
        return float(run.sample_time)
    step = pose_resolution(result.robot)[axis]
    if kind == "integral":
        return step * float(run.t[-1] - run.t[0])
    return step


def _unit(kind: str, axis: int) -> str:
    if kind == "time":
        return "s"
    base = "rad" if AXES[axis] == "theta" else "m"
    return f"{base} s" if kind == "integral" else base


def advantage_section(result: PipelineResult) -> list[str]:
    """ISMC against the tuned PID and a PID with the ISMC's equivalent gains, cell by cell."""
    step = pose_resolution(result.robot)
    lines = [
        "## 4. How much of ISMC's advantage comes from its equivalent gains",
        "",
        "Inside its boundary layer the ISMC is a linear PID with gains K_p + rho K_d/Phi, "
        "rho K_p/Phi and K_d + rho/Phi (section 2), far above the tuned PID's, which has "
        "the bandwidth of ISMC's PD part. A PID with exactly the equivalent gains ran beside "
        "them in every case of section 3. It is not the ISMC itself: it starts its integral "
        "at 0 where the ISMC stores its initial error terms (s(0) = 0), and its anti-windup "
        "gain is sqrt(K_i K_d) where the ISMC's is K_p, which matters while the drives "
        "saturate at the start.",
        "",
        "Each cell asks how much of ISMC's improvement over the tuned PID the equivalent PID "
        "also gets, (m_PID - m_equivalent) / (m_PID - m_ISMC), lower values being better. A "
        "percentage is given only where it is one: where ISMC's improvement is real (more "
        f"than {100 * MATERIAL_IMPROVEMENT:.0f} % of the PID's value and more than the "
        "resolution) and the equivalent PID lands between the tuned PID and the ISMC. The "
        f"resolution is one encoder count of one wheel: {1e6 * step[0]:.1f} um on x and y, "
        f"{1e3 * step[2]:.3g} mrad on theta (times the run's duration for IAE), and one "
        "sample for settling times; a smaller difference could not be measured on the robot "
        "and is reported as no difference.",
        "",
    ]
    rows = []
    cells: dict[str, list[Comparison]] = {title: [] for title, _, _ in _ADVANTAGE_METRICS}
    for case in result.cases:
        if "pid_equivalent" not in case.metrics:
            continue
        for title, name, kind in _ADVANTAGE_METRICS:
            values = _values(case, name)
            found = [
                compare(values, i, resolution=_resolution(result, case, kind, i)) for i in range(3)
            ]
            cells[title] += found
            rows.append(
                [
                    f"{case.scenario}, {case.plant}, {case.sensing}",
                    title,
                    *(c.text(_unit(kind, i)) for i, c in enumerate(found)),
                ]
            )
    lines += table(["case", "metric", *AXES], rows)
    lines += _summary(cells)
    lines += _verdict(result, cells)
    return lines


def _summary(cells: dict[str, list[Comparison]]) -> list[str]:
    header = [
        "metric",
        "no difference",
        "ISMC not better",
        "ISMC better",
        "equivalent gets none",
        "part (median)",
        "all",
        "all, and more",
    ]
    rows = []
    for title, found in cells.items():
        count = {
            kind: sum(c.kind == kind for c in found)
            for kind in ("below_resolution", "not_better", "none", "part", "all", "beyond")
        }
        better = count["none"] + count["part"] + count["all"] + count["beyond"]
        parts = [c.share for c in found if c.kind == "part" and c.share is not None]
        median = f" ({100 * statistics.median(parts):.0f} %)" if parts else ""
        rows.append(
            [
                title,
                count["below_resolution"],
                count["not_better"],
                better,
                count["none"],
                f"{count['part']}{median}",
                count["all"],
                count["beyond"],
            ]
        )
    return table(header, rows)


def _verdict(result: PipelineResult, cells: dict[str, list[Comparison]]) -> list[str]:
    found = [c for group in cells.values() for c in group]
    better = [c for c in found if c.kind in ("none", "part", "all", "beyond")]
    half = [
        c
        for c in better
        if c.kind in ("all", "beyond") or (c.kind == "part" and (c.share or 0) >= 0.5)
    ]
    lines: list[str] = []
    if not better:
        lines.append(
            "In plain words: ISMC did not beat the tuned PID by a material margin in any cell."
        )
    else:
        most = len(half) > len(better) / 2
        lines.append(
            f"In plain words: in {len(better)} of {len(found)} cells ISMC beats the tuned PID by "
            f"a real margin; in {len(half)} of those the PID with ISMC's equivalent gains gets at "
            "least half of that improvement. "
            + (
                "Most of ISMC's advantage in this comparison therefore comes from its high "
                "equivalent gains inside the boundary layer, not from the sliding mode as such."
                if most
                else "Here most of the advantage does not come from the equivalent gains alone."
            )
        )
    lines += [""]
    encoder = [c for c in result.cases if c.sensing == "encoder" and EQUIVALENT_PID in c.metrics]
    if encoder:
        parts = [
            f"{c.scenario}: tuned PID {c.metrics[TUNED_PID].chattering:.4g} V, ISMC "
            f"{c.metrics[ISMC_RUN].chattering:.4g} V, equivalent PID "
            f"{c.metrics[EQUIVALENT_PID].chattering:.4g} V"
            + (
                f", super-twisting {c.metrics[STA_RUN].chattering:.4g} V"
                if STA_RUN in c.metrics
                else ""
            )
            for c in encoder
        ]
        lines += [
            "The price of high gains shows with encoder sensing, as chattering (the total "
            "variation of the wheel voltages): " + "; ".join(parts) + ".",
            "",
        ]
    lines += certificate_lines(result, where="advantage")
    return lines
