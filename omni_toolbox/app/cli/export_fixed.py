"""``omni-toolbox export --real fixed``: the integer-only export, its checks and its PIL.

The fixed-point half of :mod:`omni_toolbox.app.cli.export` (which parses the options
and calls :func:`export_fixed_command`): the declared ranges as keyword arguments, the
export into a guarded output folder, its accuracy line and warning, ``--verify`` and
``--pil``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import click

from omni_toolbox.app.cli.options import options_named
from omni_toolbox.app.manifest import OutputFolder
from omni_toolbox.app.outputs import to_json
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains

__all__ = ["export_fixed_command", "operating_ranges", "paths_under"]


def paths_under(out: Path, directory: Path, files: tuple[Path, ...]) -> dict[str, object]:
    """The path fields of an export into ``directory``, moved under ``out``, for ``replace``."""
    return {"directory": out, "files": tuple(out / path.relative_to(directory) for path in files)}


def operating_ranges(
    pose: float | None, error: str | None, velocity: str | None, acceleration: str | None
) -> dict[str, object]:
    """The declared ranges given, as keyword arguments of ``export_fixed``."""
    from omni_toolbox.app.cli.options import float_list, option_name

    ranges: dict[str, object] = {}
    if pose is not None:
        ranges["pose_range"] = pose
    for name, text in (
        ("error_range", error),
        ("velocity_range", velocity),
        ("acceleration_range", acceleration),
    ):
        if text is not None:
            values = float_list(name, text, 3)
            if not all(0.0 < v < float("inf") for v in values):
                raise ParameterError(
                    f"{option_name(name)} must be 3 finite numbers > 0, got {text!r}"
                )
            ranges[name] = values
    return ranges


def export_fixed_command(
    params: object,
    gains: Gains,
    out: Path,
    prefix: str,
    controller: str,
    parameters: str,
    verify: bool,
    *,
    ranges: dict[str, object],
    parameter_range: float | None = None,
    hold_duration: float | None = None,
    lowering: str = "auto",
    force: bool,
    inputs: dict[str, Path | None] | None = None,
    pil_targets: tuple[str, ...] = (),
    as_json: bool = False,
    robot_source: str,
    gains_source: str,
) -> None:
    """``--real fixed``: the integer-only export (:mod:`omni_toolbox.codegen.fixed`).

    With ``as_json`` the PIL results are the only output on stdout (JSON), as for the
    floating exports; every other line goes to stderr.
    """
    from omni_toolbox.codegen.fixed.checks.accuracy import VOLTAGE_TARGET
    from omni_toolbox.codegen.fixed.checks.hold import HOLD_SECONDS
    from omni_toolbox.codegen.fixed.checks.limits import RANGE_OPTIONS
    from omni_toolbox.codegen.fixed.checks.verify import verify_fixed
    from omni_toolbox.codegen.fixed.export import export_fixed, fixed_file_names
    from omni_toolbox.codegen.fixed.lowering.parameters import DEFAULT_FACTOR

    if parameter_range is not None and parameters != "vector":
        raise click.UsageError("--parameter-range applies to --parameters vector only")
    if hold_duration is not None:
        from omni_toolbox.codegen.fixed.checks.hold import check_hold_seconds

        with options_named(RANGE_OPTIONS):  # before anything is written
            check_hold_seconds(hold_duration)
    names = fixed_file_names(prefix, controller)
    prepared = OutputFolder.prepare("--out", out, names, force=force, inputs=inputs, owner="export")
    with prepared as folder:
        staging = folder.path
        with options_named(RANGE_OPTIONS):  # errors name the options as typed
            result = export_fixed(
                params,  # type: ignore[arg-type]
                gains,
                staging,
                kind=controller,
                prefix=prefix,
                parameters=parameters,  # type: ignore[arg-type]
                parameter_range=DEFAULT_FACTOR if parameter_range is None else parameter_range,
                lowering=lowering,  # type: ignore[arg-type]
                hold_seconds=HOLD_SECONDS if hold_duration is None else hold_duration,
                robot_source=robot_source,
                gains_source=gains_source,
                **ranges,  # type: ignore[arg-type]
            )
        folder.record(names)
        folder.commit()
    result = dataclasses.replace(result, **paths_under(out, result.directory, result.files))  # type: ignore[arg-type]
    kind = "precise" if result.law.precise else "fast"
    click.echo(
        f"wrote {result.api} (fixed, {parameters} parameters, {kind} lowering)"
        f" to {result.directory}:",
        err=as_json,
    )
    for path in result.files:
        click.echo(f"  {path.relative_to(result.directory)}", err=as_json)
    accuracy = result.accuracy
    click.echo(f"fixed point: {accuracy.line()}", err=as_json)
    if not accuracy.meets_target:
        figure = accuracy.worst_name
        remedy = (
            "even with the precise lowering; narrow the declared ranges (--pose-range,"
            " --error-range, --velocity-range, --acceleration-range, --parameter-range,"
            " --hold-duration) or use --real float"
            if result.law.precise
            else "with the fast lowering; try --lowering precise"
        )
        click.echo(
            f"warning: fixed point: {figure} {accuracy.worst * 1e3:.2f} mV is above the"
            f" {VOLTAGE_TARGET * 1e3:g} mV target {remedy}",
            err=True,
        )
    failed = False
    if verify:
        report = verify_fixed(result)
        click.echo(report.format(), err=as_json)
        failed = not report.passed
    if pil_targets:
        from omni_toolbox.firmware import fixed_pil_json, fixed_pil_lines

        if as_json:
            document, passed = fixed_pil_json(result, pil_targets)
            click.echo(to_json(document, indent=2))
        else:
            lines, passed = fixed_pil_lines(result, pil_targets)
            click.echo("\n".join(lines))
        failed = failed or not passed
    if failed:
        raise SystemExit(1)
