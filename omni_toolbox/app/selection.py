"""Which design ``omni-toolbox design`` makes when it is given no spec: the best certified one.

The paper's own design (``omega_n = 10 rad/s``, ``zeta = 1``, from the paper's step
start) is not certified on the built-in robot: its first sample asks about twice what the
drives give (``design.start``). Two designs keep a guarantee:

* the **shaped start at the paper's bandwidth**: the same gains' spec, for a reference
  that starts at the robot and joins the paper's path by a join time
  (:mod:`design.start`);
* the **fastest certified step start**: the paper's start, at the largest bandwidth the
  certificate allows (:func:`design.search.fastest`).

:func:`choose_design` designs both, and the paper's design (carried on not certified, to
show beside them), and chooses among the certified ones the one with the smaller proven
steady error (the largest of its x and y bounds over the last second): that is the
tracking the certificate guarantees. :attr:`DesignChoice.why` says which, with the figures.
When neither certifies the paper's design is used, marked not certified.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from omni_toolbox.exceptions import SpecError

if TYPE_CHECKING:
    from design.tune import Design

__all__ = ["DesignChoice", "DesignOption", "choose_design"]

PAPER_OMEGA_N = 10.0
"""The paper's bandwidth, rad/s (``Gains.default()``), with ``zeta = 1``."""


@dataclass(frozen=True)
class DesignOption:
    """One design :func:`choose_design` considered."""

    label: str
    design: Design | None
    """None when it could not be made (``reason`` says why)."""
    reason: str = ""

    @property
    def certified(self) -> bool:
        """True when the design exists and is certified."""
        return self.design is not None and bool(self.design.certified)

    @property
    def steady(self) -> float:
        """The proven steady error, the larger of x and y (m); inf when not certified."""
        if not self.certified or self.design is None or self.design.sampled is None:
            return float("inf")
        return max(self.design.sampled.steady_error[:2])


@dataclass(frozen=True)
class DesignChoice:
    """What :func:`choose_design` chose, what else it considered, and why."""

    chosen: Design
    paper: Design | None
    """The paper's design (step start, ``omega_n = 10``), when it is not the one chosen."""
    options: tuple[DesignOption, ...]
    why: str
    automatic: bool


def choose_design(
    robot: Any,
    *,
    spec: Any,
    start: str | None,
    options: dict[str, Any],
) -> DesignChoice:
    """The design of ``omni-toolbox design`` (module docstring).

    ``spec`` or ``start`` given: that design alone (the start defaults to the step), carried
    on not certified if need be. Both None: the automatic choice. ``options`` are those of
    :func:`design.tune.tune` besides the spec, the start and ``allow_saturation``.
    """
    from design.specs import PoleSpec
    from design.tune import tune

    if spec is not None or start is not None:
        design = tune(
            spec=PoleSpec(omega_n=PAPER_OMEGA_N, zeta=1.0) if spec is None else spec,
            start=start or "step",  # type: ignore[arg-type]
            allow_saturation=True,
            **options,
        )
        return DesignChoice(design, None, (DesignOption("as given", design),), "as given", False)
    paper_spec = PoleSpec(omega_n=PAPER_OMEGA_N, zeta=1.0)
    paper = tune(spec=paper_spec, start="step", allow_saturation=True, **options)
    considered = [_shaped(paper_spec, options), _fastest(options)]
    certified = [option for option in considered if option.certified]
    if not certified:
        why = (
            "Neither a shaped start at the paper's bandwidth nor any step-start bandwidth "
            "certifies (" + "; ".join(f"{o.label}: {o.reason}" for o in considered) + "), so "
            "this is the paper's design, not certified."
        )
        return DesignChoice(paper, None, tuple(considered), why, True)
    best = min(certified, key=lambda option: option.steady)
    return DesignChoice(best.design, paper, tuple(considered), _why(best, considered), True)  # type: ignore[arg-type]


def _shaped(spec: Any, options: dict[str, Any]) -> DesignOption:
    from design.tune import tune

    label = f"shaped start at the paper's omega_n {PAPER_OMEGA_N:g} rad/s"
    try:
        design = tune(spec=spec, start="shaped", allow_saturation=True, **options)
    except SpecError as error:
        return DesignOption(label, None, str(error))
    reason = "" if design.certified or design.certificate is None else design.certificate.reason
    return DesignOption(label, design, reason)


def _fastest(options: dict[str, Any]) -> DesignOption:
    from design.search import fastest

    label = "fastest certified step start"
    try:
        found = fastest(None, **options)
    except SpecError as error:
        return DesignOption(label, None, str(error))
    omega = found.design.gains.spec.get("omega_n")
    return DesignOption(f"{label} (omega_n {omega:.3g} rad/s)", found.design)


def _why(best: DesignOption, considered: Sequence[DesignOption]) -> str:
    """One paragraph: which design, and the figures that decide."""
    figures = []
    for option in considered:
        if option.certified:
            figures.append(f"{option.label}: proven steady error {1e3 * option.steady:.3g} mm")
        else:
            figures.append(f"{option.label}: not certified ({option.reason})")
    text = (
        f"Chosen: the {best.label}, the certified design with the smaller proven steady error "
        "(the largest x or y error bound over the last second, for every plant of the box): "
        + "; ".join(figures)
        + "."
    )
    if best.design is not None and best.design.start == "shaped":
        joins = ", ".join(f"{t:.3g}" for t in best.design.join_times)
        text += (
            " The price of the shaped start: the robot follows a reference that starts where "
            f"it stands and joins the paper's path by {joins} s, not the path itself from t = 0 "
            "(firmware reproduces the join: README, shaped start). Faster shaped designs may "
            "certify too (`tune --fastest --start shaped` finds the fastest), but the "
            "certificate assumes ideal sensing, and higher gains amplify the encoders' "
            "quantisation (the encoder runs of section 3): design keeps the paper's bandwidth."
        )
    return text
