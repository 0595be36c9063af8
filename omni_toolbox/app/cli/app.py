"""``omni-toolbox app``: the live design page in the browser (:mod:`omni_toolbox.app.live`).

Usage::

    omni-toolbox app [--robot FILE] [--uncertainty FILE] [--gains FILE] [--port N]
        [--no-browser]

Serves a page on 127.0.0.1 only (a free port unless ``--port``; the address is printed
on start) with the spec, sample rate, scenario, start, uncertainty box, loads and
voltage limit as controls, and the certificate verdict, the worst-case voltage per
wheel, poles, margins, the equivalent PID, the scenario's simulations and the firmware
figures as live views, each what ``omni-toolbox tune`` (and ``simulate``, ``export``)
computes for the same options. ``--gains FILE`` starts from the design a gains file
records (its spec, nearest on the speed grid, sample rate, scenarios, start and box).
Ctrl-C or SIGTERM stops the server with one line and status 130 or 143. Without Bokeh
(the ``app`` extra) the command says what to install and exits 2.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from omni_toolbox.app.cli.options import (
    gains_option,
    load_robot,
    load_uncertainty,
    robot_option,
    uncertainty_option,
)

__all__ = ["command"]


@click.command("app")
@robot_option()
@uncertainty_option
@gains_option("Start from the design this gains TOML records (omni-toolbox tune --out).")
@click.option(
    "--port",
    type=click.IntRange(0, 65535),
    default=0,
    show_default=True,
    help="Port on 127.0.0.1; 0: a free one.",
)
@click.option("--no-browser", is_flag=True, help="Do not open the browser; print the address.")
def command(
    robot: Path | None,
    uncertainty: Path | None,
    gains_path: Path | None,
    port: int,
    no_browser: bool,
) -> None:
    """Serve the live design page on 127.0.0.1 (the design of tune, certified, live)."""
    from omni_toolbox.app.live import require_bokeh

    require_bokeh()
    from omni_toolbox.app.live.inputs import LiveInputs
    from omni_toolbox.app.live.server import serve

    params = load_robot(robot)
    box = load_uncertainty(uncertainty)
    initial = LiveInputs(
        robot=params,
        uncertainty=box,
        robot_file=None if robot is None else str(robot),
        uncertainty_file=None if uncertainty is None else str(uncertainty),
        robot_as_given=params,
        uncertainty_as_given=box,
    )
    if gains_path is not None:
        initial = _from_gains(initial, gains_path, uncertainty is None)
    serve(
        initial,
        port=port,
        browser=not no_browser,
        gains_file=None if gains_path is None else str(gains_path),
        announce=lambda line: click.echo(line),
    )


def _from_gains(initial: Any, path: Path, box_from_file: bool) -> Any:
    """The page's first design: what the gains file records (module docstring)."""
    from design.specs import PoleSpec, TransientSpec
    from omni_toolbox.app.live.inputs import LEVELS, SCENARIO_CHOICES, level_of
    from omni_toolbox.exceptions import InputFileError
    from omni_toolbox.gains import Gains
    from omni_toolbox.uncertainty import UncertaintySpec

    gains = Gains.from_toml(path)
    spec = gains.spec or {}
    method = spec.get("method")
    if method == "poles":
        form, shape = "poles", float(spec["zeta"])
        level = level_of(PoleSpec(omega_n=float(spec["omega_n"]), zeta=shape))
    elif method == "transient":
        form, shape = "transient", float(spec["overshoot_percent"])
        level = level_of(TransientSpec(settling_time=float(spec["settling_time"]), overshoot=shape))
    else:
        raise InputFileError(
            f"--gains {path}: its spec is {method!r}; the page designs from an omega_n/zeta or "
            "settling-time/overshoot spec"
        )
    scenarios = tuple(spec.get("scenarios", ("line", "circle")))
    if scenarios not in SCENARIO_CHOICES.values():
        scenarios = ("line", "circle")
    changes: dict[str, Any] = dict(
        form=form,
        level=min(max(level, LEVELS[0]), LEVELS[1]),
        shape=shape,
        sample_rate=float(round(1.0 / gains.sample_time)),
        scenarios=scenarios,
        start=str(spec.get("start", "step")),
    )
    if box_from_file and gains.uncertainty:
        box = UncertaintySpec.from_mapping(gains.uncertainty, source=f"--gains {path}")
        changes.update(uncertainty=box)
    return initial.replace(**changes)
