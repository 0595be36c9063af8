"""The sections of ``report.md`` on how the design was chosen and on the paper's own design.

``design`` without a spec chooses the best certified design
(:mod:`omni_toolbox.app.selection`) and simulates the paper's design (``omega_n = 10``,
the paper's step start) beside it: :func:`choice_section` says what was considered and
why this one; :func:`paper_result` is the pipeline result seen through the paper's design
and its runs, for the reproduction sections.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from omni_toolbox.app.markdown import table

if TYPE_CHECKING:
    from omni_toolbox.app.results import PipelineResult

__all__ = ["choice_section", "opening_claim", "paper_result", "start_text"]


def opening_claim(reason: str) -> str:
    """The certificate's line as the report's first sentence: the claim, then its terms."""
    head, found, claim = reason.partition("): ")
    if not found or not head.startswith("certified ("):
        return f"{reason[:1].upper()}{reason[1:]}."
    return f"{claim[:1].upper()}{claim[1:]} ({head.removeprefix('certified (')})."


def start_text(start: str, joins: tuple[float, ...] = ()) -> str:
    """How the runs start, in words."""
    if start != "shaped":
        return "from the paper's step start (the robot 17-19 cm off the path at t = 0)"
    times = ", ".join(f"{t:.3g}" for t in joins)
    return (
        "from the shaped start (the reference starts at the robot, at rest, and joins the "
        f"paper's path by {times} s)"
    )


def choice_section(result: PipelineResult) -> list[str]:
    """Why this design (only when ``design`` chose it), with the paper's design beside it."""
    choice = result.choice
    if choice is None or not choice.automatic:
        return []
    rows = []
    for option in choice.options:
        design = option.design
        if design is None:
            rows.append((option.label, "-", "no", option.reason))
            continue
        proven = (
            ", ".join(f"{1e3 * v:.3g}" for v in design.sampled.steady_error[:2]) + " mm"
            if option.certified and design.sampled is not None
            else "-"
        )
        worst = max(design.certificate.voltage_needed) if design.certificate else float("nan")
        rows.append(
            (
                option.label,
                f"{worst:.3g} V",
                "yes" if option.certified else "no",
                proven if option.certified else option.reason,
            )
        )
    lines = [
        "## How this design was chosen",
        "",
        "`design` was given no spec, so it designed the candidates below and kept the best "
        "certified one (`omni_toolbox.app.selection`). " + choice.why,
        "",
        *table(
            ["candidate", "worst wheel", "certified", "proven steady error x, y / why not"], rows
        ),
    ]
    if choice.paper is not None:
        lines += [
            "The paper's own design (omega_n 10 rad/s, zeta 1, from the paper's step start) is "
            f"simulated beside it, as the paper's reproduction (`paper_*` files, section 3b): "
            f"{choice.paper.certificate.reason if choice.paper.certificate else 'no certificate'}.",
            "",
        ]
    return lines


def paper_result(result: PipelineResult) -> PipelineResult | None:
    """``result`` with the paper's design and its runs, or None when there are none."""
    choice = result.choice
    if choice is None or not result.paper_cases:
        return None
    paper = choice.paper or result.design
    return dataclasses.replace(result, design=paper, cases=result.paper_cases)
