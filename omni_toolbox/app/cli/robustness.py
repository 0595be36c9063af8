"""``omni-toolbox robustness``: a Monte Carlo campaign over the uncertainty box.

Usage::

    omni-toolbox robustness [--samples 1000] [--uncertainty unc.toml] [--gains gains.toml]
        [--robot robot.toml] [--scenario line|circle] [--duration 4] [--controller ismc]
        [--workers N | --scheduler ADDRESS] [--seed 0] [--out DIR [--force]] [--json]
        [--start step|shaped [--join-time S]]

Without ``--gains`` the gains are tuned for the uncertainty spec first
(``omni-toolbox tune`` with its defaults), so the campaign checks the design
against the box it was designed for (with ``--start``: for that start). ``--start shaped``
runs the reference of the shaped start (``design.start``) with the gains' join time; the
drawn initial poses are offsets from the pose where it starts. ``--scheduler`` sends the chunks to a
``dask.distributed`` scheduler (``pip install omni-toolbox[distributed]``).

Bounds: ``--samples`` at most :data:`MAX_SAMPLES` (and what fits in half the
memory available), ``--workers`` at most :data:`MAX_WORKERS` (and never more
than the usable cores), ``--duration`` in (1, :data:`MAX_DURATION`] s. The
output folder is checked before the campaign starts (``omni_toolbox.app.outputs``);
its files are written only once the campaign is complete. Ctrl-C or SIGTERM
stops the campaign within a fraction of a second, its worker processes with it.
"""

from __future__ import annotations

import contextlib
import math
import sys
from concurrent.futures import Executor
from pathlib import Path
from typing import TYPE_CHECKING

import click

from omni_toolbox import controllers
from omni_toolbox.app.cli.options import (
    force_option,
    gains_option,
    load_gains,
    load_robot,
    load_uncertainty,
    named_folder,
    options_named,
    robot_option,
    uncertainty_option,
)
from omni_toolbox.app.cli.start import parse_join_time, start_options, started_case
from omni_toolbox.app.manifest import OutputFolder
from omni_toolbox.app.notes import certificate_note
from omni_toolbox.app.outputs import check_paths_distinct, to_json
from omni_toolbox.exceptions import InputFileError, ParameterError
from omni_toolbox.gains import Gains

if TYPE_CHECKING:
    from omni_toolbox.scenarios import Scenario

__all__ = ["MAX_DURATION", "MAX_SAMPLES", "MAX_WORKERS", "command", "designed_error_bound"]

MAX_SAMPLES = 1_000_000
"""Most samples of one campaign (about half an hour on two cores at 4 s each)."""
MAX_WORKERS = 256
"""Most worker processes one may ask for; the campaign uses no more than the usable cores."""
MAX_DURATION = 600.0
"""Longest simulated run, s."""
OUTPUT_NAMES = ("robustness.png", "robustness.json")


@click.command("robustness")
@click.option(
    "--samples",
    type=click.IntRange(1, MAX_SAMPLES),
    default=1000,
    show_default=True,
    help=f"Plants drawn from the box, 1 to {MAX_SAMPLES:,}.",
)
@uncertainty_option
@gains_option("Gains TOML from 'omni-toolbox tune'; default: tune for the uncertainty spec.")
@robot_option()
@click.option(
    "--scenario",
    type=click.Choice(["line", "circle"]),
    default="line",
    show_default=True,
    help="The paper's trajectory every sample tracks, from its initial pose (Section VI).",
)
@click.option(
    "--duration",
    type=float,
    default=None,
    help=f"s, in (1, {MAX_DURATION:g}]; default the scenario's (4 s).",
)
@click.option(
    "--controller",
    type=click.Choice(controllers.names()),
    default=controllers.ISMC.name,
    show_default=True,
    help="ismc: the paper's integral sliding mode (judged against the designed bound); "
    "pid: the tuned PID, eq. (36); smc: classical sliding mode with a reaching phase; "
    "sta: super-twisting on the ISMC's sliding variable (omni_toolbox.controllers).",
)
@click.option(
    "--workers",
    type=click.IntRange(1, MAX_WORKERS),
    default=None,
    help=f"Local worker processes, 1 to {MAX_WORKERS}; default and at most: the usable cores.",
)
@click.option(
    "--scheduler",
    default=None,
    help="Address of a dask.distributed scheduler to run on instead of local processes.",
)
@click.option(
    "--seed",
    type=click.IntRange(0, 2**63 - 1),
    default=0,
    show_default=True,
    help="Random seed of the samples.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False),
    default=None,
    callback=named_folder,
    help="Write robustness.png (histograms) and robustness.json here.",
)
@force_option(writes="folder")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
@start_options("step")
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
    force: bool,
    as_json: bool,
    start: str,
    join_time: str | None,
) -> None:
    """Monte Carlo robustness campaign over the uncertainty box."""
    from omni_toolbox.robustness import (
        plot_histograms,
        run_campaign,
        sample_campaign,
        summary,
        summary_table,
    )
    from omni_toolbox.robustness.budget import plan_campaign, usable_cores
    from omni_toolbox.scenarios import scenario as get_scenario

    if duration is not None and not (math.isfinite(duration) and 1.0 < duration <= MAX_DURATION):
        raise ParameterError(
            f"--duration must be a number of seconds in (1, {MAX_DURATION:g}] (the last second "
            f"is the steady window), got {duration!r}"
        )
    if scheduler is not None and not scheduler.strip():
        raise ParameterError(
            f"--scheduler must be a scheduler's address (tcp://host:8786), got {scheduler!r}"
        )
    inputs = {"--robot": robot, "--uncertainty": uncertainty, "--gains": gains_path}
    check_paths_distinct(inputs, {"--out": out})
    params = load_robot(robot)
    spec = load_uncertainty(uncertainty)
    gains = None if gains_path is None else load_gains(gains_path, params)
    case = get_scenario(scenario)
    sample_time = 1e-3 if gains is None else gains.sample_time
    steps = round((case.duration if duration is None else duration) / sample_time) + 1
    with options_named({"samples": "--samples"}):
        plan = plan_campaign(samples, steps=steps, workers=None if scheduler else workers)
    if workers is not None and not scheduler and plan.workers < workers:
        click.echo(
            f"note: --workers {workers}: using {plan.workers}, as many as are useful "
            f"({usable_cores()} usable cores, {plan.chunks} chunks of up to {plan.chunk} runs)",
            err=True,
        )
    folder = (
        None
        if out is None
        else OutputFolder.prepare(
            "--out", out, OUTPUT_NAMES, force=force, inputs=inputs, owner="robustness"
        )
    )
    with folder if folder is not None else contextlib.nullcontext():
        executor = _dask_executor(scheduler) if scheduler else None
        if gains is None:
            from design.tune import tune

            # A design whose drives saturate is still measured, and said to be not certified.
            joins = parse_join_time(join_time, start)
            gains = tune(
                params,
                uncertainty=spec,
                allow_saturation=True,
                start=start,  # type: ignore[arg-type]
                join_time=None if joins is None else (joins[0] if len(joins) == 1 else joins),
            ).gains
        note = certificate_note(gains)
        if note is not None:
            click.echo(note, err=True)
        case, notes = started_case(scenario, start, join_time, gains, params)
        for line in notes:
            click.echo(line, err=True)
        drawn = sample_campaign(spec, case, samples=samples, seed=seed)
        with click.progressbar(length=samples, label="simulating", file=sys.stderr) as bar:
            result = run_campaign(
                drawn,
                case,
                robot=params,
                gains=gains,
                controller=controller,
                duration=duration,
                error_bound=designed_error_bound(gains, case, duration=duration),
                workers=workers,
                executor=executor,
                progress=bar.update,
            )
        info = summary(result, gains=gains)
        if folder is not None:
            text = to_json(info, indent=2) + "\n"
            folder.write(
                {
                    "robustness.png": lambda path: plot_histograms(result, path),
                    "robustness.json": lambda path: path.write_text(text, encoding="utf-8"),
                }
            )
            folder.commit()
    click.echo(to_json(info) if as_json else summary_table(result, gains=gains))


def designed_error_bound(
    gains: Gains,
    scenario: Scenario | None = None,
    *,
    duration: float | None = None,
    pose_spread: tuple[float, float, float] | None = None,
) -> tuple[float, float, float]:
    """The steady error the design allows per axis (m, m, rad).

    ``||h||_1 Phi`` (``design.bounds``), plus, given the campaign's ``scenario``,
    what the PD transient from the campaign's initial errors (the scenario's,
    offset by up to ``pose_spread``, default the campaign's
    ``robustness.sampling.DEFAULT_POSE_SPREAD``) leaves in the last second of ``duration``
    (``design.transient.residual_over_box``): a slow design has not settled by then.
    """
    import numpy as np

    from design.bounds import error_gains
    from design.transient import initial_error, residual_over_box
    from omni_toolbox.robustness.sampling import DEFAULT_POSE_SPREAD

    bound = np.array([error_gains(axis.kp, axis.kd)[0] * axis.phi for axis in gains.axes])
    if scenario is not None:
        error, rate = initial_error(scenario)
        kp = np.array([axis.kp for axis in gains.axes])
        kd = np.array([axis.kd for axis in gains.axes])
        span = scenario.duration if duration is None else duration
        spread = np.asarray(DEFAULT_POSE_SPREAD if pose_spread is None else pose_spread)
        bound = bound + residual_over_box(kp, kd, np.abs(error) + spread, rate, span)
    return float(bound[0]), float(bound[1]), float(bound[2])


def _dask_executor(address: str) -> Executor:
    try:
        from distributed import Client
    except ImportError:
        raise InputFileError(
            "--scheduler needs dask.distributed: pip install 'omni-toolbox[distributed]'"
        ) from None
    return Client(address).get_executor()
