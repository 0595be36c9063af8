"""``omni-toolbox export``: C code of the ISMC or PID law with CasADi, optionally verified.

Writes ``<prefix>_<controller>.h/.c``, ``Makefile``, ``CMakeLists.txt`` and
``example/main.c`` into ``--out`` (see :mod:`omni_toolbox.codegen.export`).
``--verify`` compiles and checks the export and its twin in the other
precision (:func:`omni_toolbox.codegen.verify_precisions`), prints the report
and exits with status 1 if any check fails.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import click

from omni_toolbox.app.cli import one_line
from omni_toolbox.app.cli.options import (
    force_option,
    gains_option,
    load_robot,
    options_named,
    robot_option,
    warn_if_designed_for_another_robot,
)
from omni_toolbox.app.manifest import OutputFolder, export_file_names
from omni_toolbox.app.notes import certificate_note
from omni_toolbox.app.outputs import check_paths_distinct
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains

__all__ = ["command"]


def _load_gains(path: Path | None) -> tuple[Gains, str]:
    if path is None:
        return Gains.default(), "design defaults (omni_toolbox.gains.Gains.default())"
    return Gains.from_toml(path), f"file {path}"


@click.command("export")
@robot_option(help_text="Nominal robot (TOML) of eq. (35); default: the built-in robot.")
@gains_option("Gains TOML (omni-toolbox tune); default: the design defaults.")
@click.option(
    "--out",
    type=click.Path(path_type=Path),
    default=Path("export"),
    show_default=True,
    help="Export directory (created if missing).",
)
@click.option("--prefix", default="omni", show_default=True, help="Stem of the C names.")
@click.option(
    "--real",
    type=click.Choice(["double", "float"]),
    default="double",
    show_default=True,
    help="C floating type throughout.",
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
@force_option
def command(
    robot: Path | None,
    gains_path: Path | None,
    out: Path,
    prefix: str,
    real: str,
    controller: str,
    parameters: str,
    verify: bool,
    force: bool,
) -> None:
    """Generate C code of the control law with CasADi; verify it."""
    from omni_toolbox.codegen import export_controller, verify_precisions
    from omni_toolbox.codegen.export import check_prefix

    prefix = _checked_prefix(prefix, check_prefix)
    check_paths_distinct({"--robot": robot, "--gains": gains_path}, {"--out": out})
    params = load_robot(robot)
    gains, gains_source = _load_gains(gains_path)
    if gains_path is not None:
        warn_if_designed_for_another_robot(gains, params)
    note = certificate_note(gains)
    if note is not None:
        click.echo(note, err=True)
    names = export_file_names(prefix, controller)
    with OutputFolder.prepare("--out", out, names, force=force) as folder:
        result = export_controller(
            params,
            gains,
            out,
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
    unplanned = sorted(written - set(names))
    if unplanned:
        # The export wrote a file the check above did not know of: say so, never silently.
        click.echo(
            f"note: the export also wrote {', '.join(unplanned)} (not in the manifest)", err=True
        )
    click.echo(f"wrote {result.api} ({real}) to {result.directory}:")
    for path in result.files:
        click.echo(f"  {path.relative_to(result.directory)}")
    if verify:
        from omni_toolbox.compiled import CompileError

        try:
            reports = verify_precisions(result)
        except CompileError as error:
            # The export was written; what failed is its check: status 1, as for a failed check.
            click.echo(f"error: --verify: {one_line(str(error))}", err=True)
            raise SystemExit(1) from None
        for report in reports:
            click.echo(report.format())
        if not all(r.passed for r in reports):
            raise SystemExit(1)


MAX_PREFIX = 32
"""Longest ``--prefix``: the C names are ``<prefix>_<controller>_step`` and the like, and
C99 promises only 31 significant characters of an external name."""


def _checked_prefix(prefix: str, check: Callable[[object], str]) -> str:
    if len(prefix) > MAX_PREFIX:
        raise ParameterError(f"--prefix must be at most {MAX_PREFIX} characters, got {len(prefix)}")
    with options_named({"prefix": "--prefix"}):
        return check(prefix)
