"""``omni-toolbox identify``: logged runs -> robot TOML, 95 % intervals, uncertainty box.

Usage::

    omni-toolbox identify LOG.csv [LOG.csv ...] [--robot R] [--fix NAME=VALUE ...]
        [--validate LOG.csv ...] [--out identified.toml] [--uncertainty-out unc.toml]
        [--plot fit.png] [--json]

``--robot`` gives the geometry (exact) and the starting guesses. ``--fix`` pins
known values of mass, inertia, torque_constant, back_emf_constant or
armature_resistance (SI). ``--json`` prints one JSON object with the keys
parameters, ci95 (name: [low, high], null where not identifiable), groups,
coulomb_friction, fit_percent (per log), pose_fit_percent, validation_fit_percent,
not_identifiable, remedy, fixed and assumptions.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import click

from omni_toolbox.app.cli.options import load_robot, robot_option
from omni_toolbox.exceptions import InputFileError, ParameterError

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


def _check_output(path: Path | None, what: str) -> None:
    """Fail before fitting, not after: the directory must exist (and a plot's suffix be known)."""
    if path is None:
        return
    if not path.parent.exists():
        raise InputFileError(f"{path}: cannot write the {what}: directory {path.parent} not found")
    if what == "plot" and path.suffix.lower() not in _PLOT_SUFFIXES:
        raise InputFileError(
            f"{path}: the plot must end in one of {', '.join(_PLOT_SUFFIXES)}, got {path.suffix!r}"
        )


@click.command("identify")
@click.argument("logs", nargs=-1, required=True, type=click.Path(path_type=Path))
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
    type=click.Path(path_type=Path),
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
    help="Write an uncertainty TOML covering the 95 % intervals and the friction (for tune).",
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write measured against simulated wheel angles (.png, .pdf, .svg).",
)
@click.option(
    "--friction-speed",
    type=float,
    default=None,
    help="Rim speed of the smooth Coulomb model -F tanh(v / speed), m/s, if known; "
    "default: estimated.",
)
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
    identifiable), groups, coulomb_friction, friction_speed, fit_percent,
    pose_fit_percent, validation_fit_percent, not_identifiable, remedy, fixed,
    assumptions.
    """
    from omni_toolbox.identify import (
        Log,
        identify,
        plot_fit,
        read_log,
        report_text,
        write_uncertainty,
    )

    guess = load_robot(robot)
    fixed = _parse_fix(fixes)
    for path, what in ((out, "robot"), (uncertainty_out, "uncertainty"), (plot_path, "plot")):
        _check_output(path, what)

    def read(path: Path) -> Log:
        return read_log(path, n_wheels=guess.n_wheels, counts_per_turn=guess.counts_per_wheel_turn)

    result = identify(
        [read(path) for path in logs],
        robot=guess,
        fix=fixed,
        validate=[read(path) for path in validation],
        friction_speed=friction_speed,
    )
    notes: list[str] = []
    if out is not None:
        result.robot.to_toml(out)
    if uncertainty_out is not None:
        notes = write_uncertainty(result, uncertainty_out)
    if plot_path is not None:
        plot_fit(result, plot_path)
    if as_json:
        click.echo(json.dumps(result.to_json(), indent=2))
        return
    click.echo(report_text(result))
    for note in notes:
        click.echo(f"note: {note}", err=True)
    for path in (out, uncertainty_out, plot_path):
        if path is not None:
            click.echo(f"wrote {path}")
