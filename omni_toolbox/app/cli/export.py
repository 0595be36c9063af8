"""``omni-toolbox export``: C code of the ISMC or PID law with CasADi, optionally verified.

Writes ``<prefix>_<controller>.h/.c``, ``Makefile``, ``CMakeLists.txt`` and
``example/main.c`` into ``--out`` (see :mod:`omni_toolbox.codegen.export`).
``--verify`` compiles and checks the export and its twin in the other
precision (:func:`omni_toolbox.codegen.verify_precisions`), prints the report
and exits with status 1 if any check fails. ``--pil TARGET`` (repeatable) builds the
export for that Cortex-M core and runs it under QEMU
(:func:`omni_toolbox.firmware.run_pil`); ``--json`` prints those results as JSON
(the other lines then go to stderr); exit status 1 if a target fails.

``--out`` is written as a whole (:class:`omni_toolbox.app.manifest.OutputFolder`):
into a temporary folder first, moved into place at the end, under a lock; what an
earlier export wrote there and this one does not is removed, other files are
kept, and the input files (``--robot``, ``--gains``) are never written or removed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import click

from omni_toolbox.app.cli import one_line
from omni_toolbox.app.cli.options import (
    force_option,
    gains_option,
    load_robot,
    named_folder,
    options_named,
    robot_option,
    warn_if_designed_for_another_robot,
)
from omni_toolbox.app.manifest import OutputFolder, export_file_names
from omni_toolbox.app.notes import certificate_note
from omni_toolbox.app.outputs import check_paths_distinct, to_json
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains

__all__ = ["command"]


def _under(out: Path, directory: Path, files: tuple[Path, ...]) -> dict[str, object]:
    """The path fields of an export into ``directory``, moved under ``out``, for ``replace``."""
    return {"directory": out, "files": tuple(out / path.relative_to(directory) for path in files)}


def _load_gains(path: Path | None) -> tuple[Gains, str]:
    if path is None:
        return Gains.default(), "design defaults (omni_toolbox.gains.Gains.default())"
    return Gains.from_toml(path), f"file {path}"


@click.command("export")
@robot_option(help_text="Nominal robot (TOML) of eq. (35); default: the built-in robot.")
@gains_option("Gains TOML (omni-toolbox tune); default: the design defaults.")
@click.option(
    "--out",
    type=click.Path(),
    metavar="DIRECTORY",
    default="export",
    show_default=True,
    callback=named_folder,
    help="Export directory (created if missing).",
)
@click.option(
    "--prefix",
    default="omni",
    show_default=True,
    help="Stem of the C names (omni_ismc_step, ...): a C identifier, a letter, then letters,"
    " digits or single '_' (not at the end), not a C keyword, not starting with 'casadi';"
    " short enough that every external C name is at most 31 characters (C99): at most 20"
    " characters (ismc), 21 (pid), 11 and 12 with --parameters vector.",
)
@click.option(
    "--real",
    type=click.Choice(["double", "float", "fixed"]),
    default="double",
    show_default=True,
    help="C floating type throughout, or fixed: integer-only C (int32/int64).",
)
@click.option("--controller", type=click.Choice(["ismc", "pid"]), default="ismc", show_default=True)
@click.option(
    "--parameters",
    type=click.Choice(["baked", "vector"]),
    default="baked",
    show_default=True,
    help="Gains and nominal model as constants, or in the state's parameter vector p.",
)
@click.option("--verify", is_flag=True, help="Compile and check the C against Python.")
@click.option(
    "--pose-range",
    type=click.FloatRange(min=0.0, min_open=True, max=1e4),
    default=None,
    metavar="M",
    help="--real fixed: largest |x|, |y| of pose and reference, m (default 10).",
)
@click.option(
    "--error-range",
    default=None,
    metavar="X,Y,THETA",
    help="--real fixed: largest |e| per axis, m, m, rad (default 0.5,0.5,0.5, or the"
    " design's error bound where larger); a larger error is refused with ERR_INPUT.",
)
@click.option(
    "--velocity-range",
    default=None,
    metavar="X,Y,THETA",
    help="--real fixed: largest |P_w'| and |P_des'| per axis, m/s, m/s, rad/s (default"
    " 1.5,1.5,6, or the design's velocity envelope where larger).",
)
@click.option(
    "--acceleration-range",
    default=None,
    metavar="X,Y,THETA",
    help="--real fixed: largest |P_des''| per axis, m/s^2, m/s^2, rad/s^2 (default 2,2,20).",
)
@click.option(
    "--parameter-range",
    type=click.FloatRange(min=1.0, max=16.0),
    default=None,
    metavar="F",
    help="--real fixed --parameters vector: each run-time parameter may take values in"
    " [v/F, v*F] around its design value v (default 1.25; wider costs precision).",
)
@click.option(
    "--hold-duration",
    type=float,
    default=None,
    metavar="S",
    help="--real fixed: the longest an input stays held (a robot against an obstacle, a"
    " wheel clamped), s; the integral's drift over it is measured, stated in the header and"
    " counted against the 5 mV target (default 10, at most 600).",
)
@click.option(
    "--lowering",
    type=click.Choice(["auto", "fast", "precise"]),
    default="auto",
    show_default=True,
    help="--real fixed: fast (15-bit products where the measured error allows; fewer"
    " Cortex-M0 instructions), precise (exact products, a 128-segment sin/cos table; no"
    " integral drift under long saturation) or auto (fast unless its error is above 60 % of"
    " 5 mV).",
)
@click.option(
    "--pil",
    "pil_targets",
    multiple=True,
    type=click.Choice(["cortex-m4f", "cortex-m3", "cortex-m0"]),
    metavar="TARGET",
    help="Processor in the loop: build for cortex-m4f, cortex-m3 or cortex-m0 and run it"
    " under qemu-system-arm against the host build (repeatable).",
)
@click.option(
    "--prove",
    is_flag=True,
    help="Run Frama-C Eva on the export, driven by the header's contract (any input,"
    " any sequence of calls); print the alarms per function and a verdict, exit 1 on an"
    " alarm (Debian package frama-c-base).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the --pil results as JSON.")
@force_option(writes="folder")
def command(
    robot: Path | None,
    gains_path: Path | None,
    out: Path,
    prefix: str,
    real: str,
    controller: str,
    parameters: str,
    verify: bool,
    pose_range: float | None,
    error_range: str | None,
    velocity_range: str | None,
    acceleration_range: str | None,
    parameter_range: float | None,
    hold_duration: float | None,
    lowering: str,
    pil_targets: tuple[str, ...],
    prove: bool,
    as_json: bool,
    force: bool,
) -> None:
    """Generate C code of the control law with CasADi; verify it."""
    pil_targets = tuple(dict.fromkeys(pil_targets))  # a target given twice runs once
    from omni_toolbox.codegen import export_controller, verify_precisions
    from omni_toolbox.codegen.export import check_prefix
    from omni_toolbox.firmware import require_tools, run_pil

    if as_json and not pil_targets and not prove:
        raise click.UsageError("--json needs --pil TARGET or --prove")
    if as_json and pil_targets and prove:
        raise click.UsageError("--json prints one of --pil and --prove; give one of them")
    if prove:
        from omni_toolbox.prove import require_frama_c, require_wp

        require_frama_c()  # before writing anything
        if real != "fixed":
            require_wp()  # WP proves the contracts of the float code's clips
    if verify:
        from omni_toolbox.codegen.build import require_build_tools

        # Before writing anything; a missing tool is the machine's, not a failed check: status 2.
        require_build_tools(("cc",) if real == "fixed" else ("cc", "make"), what="--verify")
    if pil_targets:
        require_tools()  # before writing anything

    prefix = _checked_prefix(prefix, check_prefix, controller, parametric=parameters == "vector")
    inputs = {"--robot": robot, "--gains": gains_path}
    check_paths_distinct(inputs, {"--out": out})
    params = load_robot(robot)
    gains, gains_source = _load_gains(gains_path)
    if gains_path is not None:
        warn_if_designed_for_another_robot(gains, params)
    note = certificate_note(gains)
    if note is not None:
        click.echo(note, err=True)
    if lowering != "auto" and real != "fixed":
        raise click.UsageError(f"--lowering applies to --real fixed only, got --real {real}")
    box = {
        "--pose-range": pose_range,
        "--error-range": error_range,
        "--velocity-range": velocity_range,
        "--acceleration-range": acceleration_range,
        "--parameter-range": parameter_range,
        "--hold-duration": hold_duration,
    }
    given = [option for option, value in box.items() if value is not None]
    if given and real != "fixed":
        raise click.UsageError(f"{given[0]} applies to --real fixed only, got --real {real}")
    if real == "fixed":
        _export_fixed(
            params,
            gains,
            out,
            prefix,
            controller,
            parameters,
            verify,
            ranges=_operating_ranges(pose_range, error_range, velocity_range, acceleration_range),
            parameter_range=parameter_range,
            hold_duration=hold_duration,
            lowering=lowering,
            force=force,
            inputs=inputs,
            pil_targets=pil_targets,
            as_json=as_json,
            robot_source=f"file {robot}" if robot else "built-in default (RobotParams.default())",
            gains_source=gains_source,
        )
        if prove and not _proved(out, as_json):
            raise SystemExit(1)
        return
    names = export_file_names(prefix, controller)
    prepared = OutputFolder.prepare("--out", out, names, force=force, inputs=inputs, owner="export")
    with prepared as folder:
        staging = folder.path
        result = export_controller(
            params,
            gains,
            staging,
            kind=controller,  # type: ignore[arg-type]
            prefix=prefix,
            real=real,  # type: ignore[arg-type]
            parametric=parameters == "vector",
            robot_source=f"file {robot}" if robot else "built-in default (RobotParams.default())",
            gains_source=gains_source,
        )
        written = {path.relative_to(result.directory).as_posix() for path in result.files}
        folder.record(sorted(written & set(names)))
        folder.commit()
    kept = tuple(p for p in result.files if p.relative_to(result.directory).as_posix() in names)
    result = dataclasses.replace(result, **_under(out, result.directory, kept))  # type: ignore[arg-type]
    unplanned = sorted(written - set(names))
    if unplanned:
        # The export wrote a file the checks did not know of: only planned files move into place.
        click.echo(
            f"note: the export also made {', '.join(unplanned)}, outside its documented layout;"
            " not kept",
            err=True,
        )
    click.echo(f"wrote {result.api} ({real}) to {result.directory}:", err=as_json)
    for path in result.files:
        click.echo(f"  {path.relative_to(result.directory)}", err=as_json)
    failed = False
    if verify:
        from omni_toolbox.compiled import CompileError

        try:
            reports = verify_precisions(result)
        except CompileError as error:
            # The export was written; what failed is its check: status 1, as for a failed check.
            click.echo(f"error: --verify: {one_line(str(error))}", err=True)
            raise SystemExit(1) from None
        for report in reports:
            click.echo(report.format(), err=as_json)
        failed = not all(r.passed for r in reports)
    if pil_targets:
        pil = run_pil(result, pil_targets)
        click.echo(to_json(pil.to_dict(), indent=2) if as_json else pil.format())
        failed = failed or not pil.passed
    if prove:
        failed = not _proved(result.directory, as_json) or failed
    if failed:
        raise SystemExit(1)


def _proved(directory: Path, as_json: bool) -> bool:
    """``--prove``: Frama-C Eva on the written export; print the report (or JSON)."""
    from omni_toolbox.prove import prove_export

    proof = prove_export(directory)
    click.echo(to_json(proof.to_dict(), indent=2) if as_json else proof.format())
    return proof.passed


def _checked_prefix(
    prefix: str, check: Callable[[object], str], controller: str, *, parametric: bool
) -> str:
    """``--prefix`` if it is a C identifier whose external names fit C99's 31 characters."""
    from omni_toolbox.codegen.export import check_external_names

    with options_named({"prefix": "--prefix"}):
        prefix = check(prefix)
        check_external_names(prefix, controller, parametric=parametric)
    return prefix


def _operating_ranges(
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


def _export_fixed(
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
    result = dataclasses.replace(result, **_under(out, result.directory, result.files))  # type: ignore[arg-type]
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
