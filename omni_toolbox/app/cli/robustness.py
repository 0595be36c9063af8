"""``omni-toolbox robustness``: a Monte Carlo campaign over the uncertainty box.

Usage::

    omni-toolbox robustness [--samples 1000] [--uncertainty unc.toml] [--gains gains.toml]
        [--robot robot.toml] [--scenario line|circle] [--duration 4] [--controller ismc]
        [--workers N | --scheduler ADDRESS] [--seed 0] [--out DIR] [--json]

Without ``--gains`` the gains are tuned for the uncertainty spec first
(``omni-toolbox tune`` with its defaults), so the campaign checks the design
against the box it was designed for. ``--scheduler`` sends the chunks to a
``dask.distributed`` scheduler (``pip install omni-toolbox[distributed]``).
"""

from __future__ import annotations

import json
import sys
from concurrent.futures import Executor
from pathlib import Path

import click

from omni_toolbox.app.cli.options import (
    gains_option,
    load_robot,
    load_uncertainty,
    robot_option,
    uncertainty_option,
)
from omni_toolbox.app.notes import certificate_note
from omni_toolbox.exceptions import InputFileError
from omni_toolbox.gains import Gains


@click.command("robustness")
@click.option("--samples", type=click.IntRange(min=1), default=1000, show_default=True)
@uncertainty_option
@gains_option("Gains TOML from 'omni-toolbox tune'; default: tune for the uncertainty spec.")
@robot_option()
@click.option(
    "--scenario", type=click.Choice(["line", "circle"]), default="line", show_default=True
)
@click.option("--duration", type=float, default=None, help="s; default the scenario's (4 s).")
@click.option(
    "--controller", type=click.Choice(["ismc", "pid", "smc"]), default="ismc", show_default=True
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Local worker processes; default all cores.",
)
@click.option(
    "--scheduler",
    default=None,
    help="Address of a dask.distributed scheduler to run on instead of local processes.",
)
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Random seed of the samples.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Write robustness.png (histograms) and robustness.json here.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
def command(
    samples: int,
    uncertainty: Path | None,
    gains_path: Path | None,
    robot: Path | None,
    scenario: str,
    duration: float | None,
    controller: str,
    workers: int | None,
    scheduler: str | None,
    seed: int,
    out: Path | None,
    as_json: bool,
) -> None:
    """Monte Carlo robustness campaign over the uncertainty box."""
    from omni_toolbox.robustness import (
        plot_histograms,
        run_campaign,
        sample_campaign,
        summary,
        summary_table,
    )
    from omni_toolbox.scenarios import scenario as get_scenario

    params = load_robot(robot)
    spec = load_uncertainty(uncertainty)
    if gains_path is None:
        from design.tune import tune

        # A design whose drives saturate is still measured, and said to be not certified.
        gains = tune(params, uncertainty=spec, allow_saturation=True).gains
    else:
        gains = Gains.from_toml(gains_path)
    note = certificate_note(gains)
    if note is not None:
        click.echo(note, err=True)
    case = get_scenario(scenario)
    drawn = sample_campaign(spec, case, samples=samples, seed=seed)
    executor = _dask_executor(scheduler) if scheduler else None
    with click.progressbar(length=samples, label="simulating", file=sys.stderr) as bar:
        result = run_campaign(
            drawn,
            case,
            robot=params,
            gains=gains,
            controller=controller,
            duration=duration,
            error_bound=designed_error_bound(gains),
            workers=workers,
            executor=executor,
            progress=bar.update,
        )
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        plot_histograms(result, out / "robustness.png")
        (out / "robustness.json").write_text(
            json.dumps(summary(result, gains=gains), indent=2, allow_nan=False)
        )
    info = summary(result, gains=gains)
    click.echo(json.dumps(info, allow_nan=False) if as_json else summary_table(result, gains=gains))


def designed_error_bound(gains: Gains) -> tuple[float, float, float]:
    """The design's ultimate bound ``||h||_1 Phi`` per axis (m, m, rad), ``design.bounds``."""
    from design.bounds import error_gains

    bound = [error_gains(axis.kp, axis.kd)[0] * axis.phi for axis in gains.axes]
    return bound[0], bound[1], bound[2]


def _dask_executor(address: str) -> Executor:
    try:
        from distributed import Client
    except ImportError:
        raise InputFileError(
            "--scheduler needs dask.distributed: pip install 'omni-toolbox[distributed]'"
        ) from None
    return Client(address).get_executor()
