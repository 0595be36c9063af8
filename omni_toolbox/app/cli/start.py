"""The ``--start step|shaped`` and ``--join-time`` options of tune, simulate, robustness, design.

``step`` is the paper's start (the reference is the path from ``t = 0``, the robot 17-19
cm off it); ``shaped`` starts the reference at the robot's pose, at rest, and joins the
path C2 by a join time (:mod:`design.start`). ``tune`` and ``design`` choose the join
time and record it in the gains (``[spec] start, join_time``); ``simulate`` and
``robustness`` replay the gains' join times, or choose them by the same rule for gains
designed with the step start.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import click

from omni_toolbox.exceptions import SpecError

__all__ = ["join_for", "parse_join_time", "start_options", "started_case"]

F = TypeVar("F", bound=Callable[..., Any])


def start_options(default: str | None = "step") -> Callable[[F], F]:
    """``--start step|shaped`` (given ``default``) and ``--join-time S[,S]``."""

    def decorate(function: F) -> F:
        function = click.option(
            "--join-time",
            default=None,
            metavar="S[,S...]",
            help="With --start shaped: the join time in s, one for every scenario or one "
            "per scenario; default: the shortest whose reference needs at most half the "
            "voltage limit (design.start).",
        )(function)
        return click.option(
            "--start",
            type=click.Choice(["step", "shaped"]),
            default=default,
            show_default=default is not None,
            help="step: the paper's start, 17-19 cm off the path; shaped: the reference "
            "starts at the robot, at rest, and joins the path C2 (README: shaped start).",
        )(function)

    return decorate


def parse_join_time(text: str | None, start: str | None) -> tuple[float, ...] | None:
    """The ``--join-time`` values (s, each > 0); None when not given.

    Raises
    ------
    SpecError
        For a value that is not a positive finite number, or with a start other than shaped.
    """
    if text is None:
        return None
    if start != "shaped":
        raise SpecError(f"--join-time {text}: applies to --start shaped only")
    values = []
    for part in text.split(","):
        try:
            value = float(part)
        except ValueError:
            value = math.nan
        if "_" in part or not (math.isfinite(value) and value > 0.0):
            raise SpecError(
                f"--join-time {text}: expected seconds > 0, comma-separated, got {part.strip()!r}"
            )
        values.append(value)
    return tuple(values)


def join_for(
    name: str,
    spec: dict[str, Any],
    given: Sequence[float] | None,
    scenario_names: Sequence[str] = ("line", "circle"),
) -> float | None:
    """The join time of scenario ``name``: given, recorded in the gains' ``[spec]``, or None.

    ``given`` holds one value for every scenario or one per name in ``scenario_names``;
    None asks :func:`design.start.join_time` to choose.
    """
    if given is not None:
        if len(given) == 1:
            return float(given[0])
        if len(given) != len(scenario_names):
            raise SpecError(
                f"--join-time: give one value, or one per scenario ({', '.join(scenario_names)}), "
                f"got {len(given)}"
            )
        return float(given[list(scenario_names).index(name)])
    recorded, names = spec.get("join_time"), spec.get("scenarios")
    shaped = spec.get("start") == "shaped" and isinstance(names, list) and name in names
    if shaped and isinstance(recorded, list) and len(recorded) == len(names):  # type: ignore[arg-type]
        return float(recorded[names.index(name)])  # type: ignore[union-attr]
    return None


def started_case(
    name: str, start: str, join_text: str | None, gains: Any, robot: Any
) -> tuple[Any, list[str]]:
    """Scenario ``name`` as ``--start`` starts it, and the notes to print (stderr).

    The join time is ``--join-time``, else the gains' recorded one, else chosen by
    :func:`design.start.join_time`. A note says so, and when the gains' certificate was
    issued for another start than the run's (it does not cover this run then).
    """
    from design.start import join_time, shaped_scenario
    from omni_toolbox.scenarios import scenario

    case = scenario(name)
    given = parse_join_time(join_text, start)
    spec = dict(gains.spec)
    notes = []
    designed = spec.get("start", "step")
    if gains.certified and designed != start:
        notes.append(
            f"note: the gains are certified for the {designed} start; this run uses the "
            f"{start} start, which the certificate does not cover"
        )
    if start != "shaped":
        return case, notes
    join = join_for(name, spec, given)
    source = "given" if given is not None else "recorded in the gains"
    recorded = join_for(name, spec, None)
    if gains.certified and recorded is not None and join != recorded:
        notes.append(
            f"note: the gains are certified for the join of {recorded:.3g} s on {name}; this "
            f"run joins by {join:.3g} s, which the certificate does not cover"
        )
    if join is None:
        join, source = join_time(robot, case), "chosen by design.start"
    notes.append(
        f"note: shaped start on {name}: the reference joins the path by {join:.3g} s ({source})"
    )
    return shaped_scenario(case, join), notes
