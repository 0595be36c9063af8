"""``omni-toolbox identify``: logged runs -> robot TOML, 95 % intervals, uncertainty box.

Usage::

    omni-toolbox identify LOG.csv [LOG.csv ...] [--robot R] [--fix NAME=VALUE ...]
        [--validate LOG.csv ...] [--out identified.toml] [--uncertainty-out unc.toml]
        [--plot fit.png] [--delay SAMPLES] [--friction coulomb|viscous] [--json]

``--robot`` gives the geometry (exact) and the starting guesses. ``--fix`` pins
known values of mass, inertia, torque_constant, back_emf_constant or
armature_resistance (SI). ``--json`` prints one JSON object with the keys
parameters, ci95 (name: [low, high], null where not identifiable), groups,
coulomb_friction, friction_speed, viscous_friction, fit_percent (per log),
pose_fit_percent, validation_fit_percent,
not_identifiable, remedy, fixed, assumptions, diagnostics (the residual tests per log
and wheel, their ``verdict`` and ``reasons``: :mod:`omni_toolbox.identify.diagnostics`)
and ci95_meaning. With the verdict ``"misfit"`` the intervals are called the model's,
not the truth's, the robot TOML says so in its header comment, and
``--uncertainty-out`` is refused (exit 2, nothing written).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import click

from omni_toolbox.app.cli.options import InputFile, force_option, load_robot, robot_option
from omni_toolbox.exceptions import ParameterError

if TYPE_CHECKING:
    from omni_toolbox.identify import Log

__all__ = ["command"]


def _parse_fix(tokens: Sequence[str]) -> dict[str, float]:
    fixes: dict[str, float] = {}
    for token in tokens:
        name, equals, text = token.partition("=")
        name = name.strip()
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not equals or not math.isfinite(value):
            raise ParameterError(
                f"--fix {token!r}: expected NAME=VALUE with a number, e.g. mass=4.2"
            )
        if name in fixes:
            raise ParameterError(f"--fix {token!r}: {name} given twice")
        fixes[name] = value
    return fixes


_PLOT_SUFFIXES = (".png", ".pdf", ".svg")


def _unique_names(logs: Sequence[Log], paths: Sequence[Path]) -> list[Log]:
    """Logs keyed by their file name, or by the path as typed where two names collide."""
    counts: dict[str, int] = {}
    for log in logs:
        counts[log.name] = counts.get(log.name, 0) + 1
    return [
        log if counts[log.name] == 1 else dataclasses.replace(log, name=str(path))
        for log, path in zip(logs, paths, strict=True)
    ]


def _check_files(
    logs: Sequence[Path],
    validation: Sequence[Path],
    robot: Path | None,
    outputs: dict[str, tuple[Path | None, tuple[str, ...], str]],
    force: bool,
) -> None:
    """Before any work: no output is an input or another output, each is writable."""
    from omni_toolbox.app.outputs import check_file_output, check_paths_distinct

    targets = {option: path for option, (path, _, _) in outputs.items()}
    check_paths_distinct({"--robot": robot}, targets)
    for path in logs:
        check_paths_distinct({"LOG": path}, targets)
    for path in validation:
        check_paths_distinct({"--validate": path}, targets)
    for option, (target, suffixes, kind) in outputs.items():
        check_file_output(option, target, suffixes=suffixes, kind=kind, force=force)


@click.command("identify")
@click.argument("logs", nargs=-1, required=True, type=InputFile("log"))
@robot_option(help_text="Geometry (exact) and starting guesses (TOML); default: built-in robot.")
@click.option(
    "--fix",
    "fixes",
    multiple=True,
    help="Repeatable NAME=VALUE (SI): mass, inertia, torque_constant, back_emf_constant, "
    "armature_resistance.",
)
@click.option(
    "--validate",
    "validation",
    multiple=True,
    type=InputFile("log"),
    help="Repeatable: a held-out log; its fit % is reported with the parameters held.",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the identified robot TOML (loadable by every command).",
)
@click.option(
    "--uncertainty-out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write an uncertainty TOML covering the 95 % intervals and the friction (for tune); "
    "refused when the residual diagnostics say misfit.",
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write measured against simulated wheel angles and the residual diagnostics "
    "(.png, .pdf, .svg).",
)
@click.option(
    "--friction-speed",
    type=float,
    default=None,
    help="Rim speed of the smooth Coulomb model -F tanh(v / speed), m/s, if known; "
    "default: estimated.",
)
@click.option(
    "--delay",
    type=int,
    default=0,
    show_default=True,
    help="Known input delay, samples: the logged u_i reach the motors this many samples "
    "late (try it when the diagnostics say misfit).",
)
@click.option(
    "--friction",
    type=click.Choice(["coulomb", "viscous"]),
    default="coulomb",
    show_default=True,
    help="Rim friction model: Coulomb per wheel, or viscous c v too (needs logged currents "
    "i_1..i_n; try it when the current residuals say misfit).",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="One JSON object on stdout, nothing else.")
def command(
    logs: Sequence[Path],
    robot: Path | None,
    fixes: Sequence[str],
    validation: Sequence[Path],
    out: Path | None,
    uncertainty_out: Path | None,
    plot_path: Path | None,
    friction_speed: float | None,
    delay: int,
    friction: str,
    force: bool,
    as_json: bool,
) -> None:
    """Identify the robot's parameters from logged voltages and encoder counts.

    \b
    Logs: CSV t, u_1..u_n, count_1..count_n (or phi_1..phi_n, rad), optional
    x, y, theta and i_1..i_n (README, "From logs to tune"). From voltages and
    encoders alone only g/M_t, g L/I_z and K_b are identifiable; --fix mass=KG
    (with K_b = K_t) or logged currents give every parameter.

    \b
    --json keys: parameters, ci95 (name: [low, high], null where not
    identifiable), groups, coulomb_friction, friction_speed, viscous_friction
    (null unless --friction viscous), fit_percent,
    pose_fit_percent, validation_fit_percent, not_identifiable, remedy, fixed,
    assumptions, diagnostics, ci95_meaning.

    \b
    Residual diagnostics per log and wheel (wheel angles, and currents where
    logged): Ljung-Box whiteness (25 lags) and
    the input-residual cross-correlation against their 99 % bands; verdict
    "consistent" or "misfit" (family-wise level 0.001). With "misfit" the
    intervals are the model's only (not 95 % intervals of the true robot), the
    --out TOML carries the verdict, and --uncertainty-out is refused.
    """
    from omni_toolbox.app.outputs import atomic_write_many, to_json
    from omni_toolbox.identify import (
        identify,
        plot_fit,
        read_log,
        report_text,
        uncertainty_box,
        uncertainty_text,
    )
    from omni_toolbox.identify.report import robot_text

    if delay < 0:
        raise ParameterError(f"--delay {delay}: expected a whole number of samples >= 0")
    guess = load_robot(robot)
    fixed = _parse_fix(fixes)
    outputs: dict[str, tuple[Path | None, tuple[str, ...], str]] = {
        "--out": (out, (".toml",), "TOML file"),
        "--uncertainty-out": (uncertainty_out, (".toml",), "TOML file"),
        "--plot": (plot_path, _PLOT_SUFFIXES, "plot"),
    }
    _check_files(logs, validation, robot, outputs, force)
    if plot_path is not None and plot_path.suffix.lower() not in _PLOT_SUFFIXES:
        raise ParameterError(
            f"--plot {plot_path}: the plot must end in one of {', '.join(_PLOT_SUFFIXES)}, "
            f"got {plot_path.suffix!r}"
        )

    def read(path: Path) -> Log:
        return read_log(path, n_wheels=guess.n_wheels, counts_per_turn=guess.counts_per_wheel_turn)

    estimation = _unique_names([read(path) for path in logs], logs)
    held = _unique_names([read(path) for path in validation], validation)
    taken = {log.name for log in estimation}
    held = [
        dataclasses.replace(log, name=str(path)) if log.name in taken else log
        for log, path in zip(held, validation, strict=True)
    ]
    result = identify(
        estimation,
        robot=guess,
        fix=fixed,
        validate=held,
        friction_speed=friction_speed,
        delay=delay,
        friction=friction,
    )
    notes: list[str] = []
    texts: dict[Path, str] = {}
    if uncertainty_out is not None:
        box, notes = uncertainty_box(result)  # refuses a misfit, before anything is written
        texts[uncertainty_out] = uncertainty_text(result, box, notes)
    if out is not None:
        texts[out] = robot_text(result)
    writers: dict[Path, Callable[[Path], object]] = {
        path: functools.partial(Path.write_text, data=text) for path, text in texts.items()
    }
    if plot_path is not None:
        figure = plot_fit(result)
        suffix = plot_path.suffix.lower().lstrip(".")
        writers[plot_path] = functools.partial(figure.savefig, dpi=110, format=suffix)
    if writers:
        given = [option for option, (path, _, _) in outputs.items() if path is not None]
        atomic_write_many(writers, option="/".join(given))
    if as_json:
        click.echo(to_json(result.to_json(), indent=2))
        return
    click.echo(report_text(result))
    for note in notes:
        click.echo(f"note: {note}", err=True)
    for path in (out, uncertainty_out, plot_path):
        if path is not None:
            click.echo(f"wrote {path}")
