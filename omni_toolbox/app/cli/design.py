"""``omni-toolbox design``: the whole pipeline in one command (:mod:`omni_toolbox.app.pipeline`).

Usage::

    omni-toolbox design [--robot robot.toml] [--uncertainty unc.toml] [spec options]
        [--start step|shaped [--join-time S]] [--scenario line|circle|FILE.csv ...]
        [--bound auto|voltage|layer] [--sample-rate 1000] [--out omni_out]

It derives and checks the model, tunes the gains, simulates both paper
scenarios (PID against ISMC, ideal and encoder sensing, nominal and perturbed
plant), exports and verifies the C, and writes ``DIR/report.md`` with the
gains, margins, bounds, metrics and figures.

With no spec and no ``--start`` it designs the best certified controller
(:mod:`omni_toolbox.app.selection`: the shaped start at the paper's bandwidth or the
fastest certified step start, whichever has the smaller proven steady error) and
simulates the paper's own design (``omega_n = 10``, step start, not certified on the
built-in robot) beside it, as ``paper_*`` files; the report says which and why. A spec or
``--start`` designs that alone (``--start`` default step, the paper's).

Progress goes to stderr stage by stage. The exit status is 0 when every check passed,
1 when a derivation or
C-verification check failed (the report says which), 2 on bad input.

``--out`` is written as a whole (:class:`omni_toolbox.app.manifest.OutputFolder`):
into a temporary folder, moved into place at the end, under a lock (a second
``design`` into the same folder refuses); an interrupted run leaves the old
output whole. The input files are never written or removed, ``--force`` or not.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import click

from omni_toolbox.app.cli.options import (
    bound_option,
    check_sample_rate,
    force_option,
    load_robot,
    load_uncertainty,
    named_folder,
    options_named,
    parse_spec,
    parse_velocity_envelope,
    robot_option,
    spec_options,
    uncertainty_option,
    velocity_envelope_option,
)
from omni_toolbox.app.cli.start import parse_join_time, start_options
from omni_toolbox.app.cli.tune import scenario_option, scenarios_given
from omni_toolbox.app.manifest import OutputFolder
from omni_toolbox.app.outputs import check_paths_distinct


@click.command("design")
@robot_option()
@uncertainty_option
@spec_options
@bound_option
@velocity_envelope_option
@click.option(
    "--sample-rate", type=float, default=1000.0, show_default=True, help="Controller rate, Hz."
)
@click.option(
    "--out",
    type=click.Path(file_okay=False),
    metavar="DIRECTORY",
    default="omni_out",
    show_default=True,
    callback=named_folder,
    help="Output directory (created if missing; see the README on what it replaces).",
)
@start_options(None)
@scenario_option
@force_option(writes="folder")
def command(
    robot: Path | None,
    uncertainty: Path | None,
    bound: str,
    velocity_envelope: str | None,
    sample_rate: float,
    out: Path,
    start: str | None,
    join_time: str | None,
    scenarios: tuple[str, ...],
    force: bool,
    **spec_values: Any,
) -> None:
    """Run the whole pipeline: derive, tune, simulate, export, report.

    With no spec and no --start: the best certified design (the shaped start at the
    paper's omega_n 10, or the fastest certified step start), with the paper's own
    omega_n 10 step-start design simulated beside it (paper_* files). A spec or --start
    designs that alone (--omega-n alone means --zeta 1; --start default step).
    Uncertified axes (the drives would saturate) do not stop it: the report
    opens by naming them. Exit 0 when every check passed, 1 when a derivation
    or C-verification check failed (the report says which), 2 on bad input.
    """
    from omni_toolbox.app.notes import certificate_note
    from omni_toolbox.app.pipeline import STAGES, planned_outputs, run_pipeline

    given = any(value is not None for value in spec_values.values())
    spec = parse_spec(spec_values, command="design") if given else None
    joins = parse_join_time(join_time, start)
    check_sample_rate(sample_rate)
    inputs = {"--robot": robot, "--uncertainty": uncertainty}
    check_paths_distinct(inputs, {"--out": out})
    # An input inside --out that the run would write: refused now, whatever --force.
    automatic = spec is None and start is None
    OutputFolder.check("--out", out, planned_outputs(automatic), force=force, inputs=inputs)
    params = load_robot(robot)
    box = load_uncertainty(uncertainty)
    began = time.perf_counter()

    def progress(stage: str) -> None:
        number = STAGES.index(stage) + 1
        elapsed = time.perf_counter() - began
        click.echo(f"[{number}/{len(STAGES)}] {stage} ... (t = {elapsed:.1f} s)", err=True)

    with options_named({"join_time": "--join-time"}):
        result = run_pipeline(
            params,
            spec=spec,
            uncertainty=box,
            sample_rate=sample_rate,
            bound=bound,
            velocity_envelope=parse_velocity_envelope(velocity_envelope),
            out_dir=out,
            progress=progress,
            force=force,
            out_option="--out",
            start=start,
            join_time=None if joins is None else (joins[0] if len(joins) == 1 else joins),
            scenarios=scenarios_given(scenarios),
        )
    total = time.perf_counter() - began
    failed = [label for label, ok, _ in result.derivation_checks if not ok]
    failed += [report.api + f" ({report.real})" for report in result.exports if not report.passed]
    note = certificate_note(result.gains)
    if note is not None:
        click.echo(f"{note} (report.md opens with it)", err=True)
    click.echo(f"done in {total:.1f} s: report {result.report}")
    click.echo(f"gains {out / 'gains.toml'}, C code {out / 'c'}")
    if failed:
        click.echo(f"FAILED checks: {', '.join(failed)} (see the report)", err=True)
        sys.exit(1)
