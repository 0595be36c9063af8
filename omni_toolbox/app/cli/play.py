"""``omni-toolbox play``: a voltage profile open loop on the simulated robot, logged.

Usage::

    omni-toolbox play PROFILE.csv [--plant-robot TRUE.toml] [--sensing ideal|encoder]
        [--disturbance SPEC ...] [--seed N] [--with-pose] [--with-currents] --out log.csv
        [--force]

Writes the identification log format (README, "From logs to tune"):
``t, u_i`` and ``count_i`` (encoder sensing) or ``phi_i`` (ideal), then
``x, y, theta`` and ``i_i`` when asked for. ``--out`` is checked before the
work by the rules of every command (``app.outputs``): not the profile or the
robot file, not a link, a device or a folder, and an existing file is never
replaced without ``--force``; it is written to a temporary name and renamed into
place. The profile's voltages must be within the plant's ``voltage_limit``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import click

from omni_toolbox.app.cli.excite import refuse_existing, replace_option
from omni_toolbox.app.cli.options import InputFile, load_robot, robot_option
from omni_toolbox.app.outputs import atomic_write, check_outputs, check_regular_input

__all__ = ["command"]


@click.command("play")
@click.argument("profile", type=InputFile("profile"))
@robot_option("--plant-robot", help_text="The true robot (TOML); default: the built-in robot.")
@click.option(
    "--sensing",
    type=click.Choice(["ideal", "encoder"]),
    default="ideal",
    show_default=True,
    help="ideal: exact wheel angles (phi_i); encoder: x4 counts (count_i), 4 encoder_ppr a turn.",
)
@click.option(
    "--disturbance",
    "disturbances",
    multiple=True,
    help="Repeatable, as for simulate: constant:fx=1 | step:fx=2,t=1 | sine:fy=1.5,freq=2 | "
    "friction:viscous=0.5,coulomb=0.3[,speed=0.01] (rim friction per wheel, N s/m and N).",
)
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Seed of the encoder zeros (where in its first count each wheel starts).",
)
@click.option("--with-pose", is_flag=True, help="Also log the true pose x, y, theta.")
@click.option("--with-currents", is_flag=True, help="Also log the wheel currents i_1..i_n.")
@click.option(
    "--current-noise",
    type=float,
    default=0.01,
    show_default=True,
    help="With --with-currents: rms of the current sensor's white noise, A (0: exact "
    "currents, which identify's residual tests call a misfit: they assume sensor noise).",
)
@click.option(
    "--out", type=click.Path(dir_okay=False, path_type=Path), required=True, help="Log CSV."
)
@replace_option
def command(
    profile: Path,
    plant_robot: Path | None,
    sensing: str,
    disturbances: Sequence[str],
    seed: int,
    with_pose: bool,
    with_currents: bool,
    current_noise: float,
    out: Path,
    force: bool,
) -> None:
    """Play a voltage profile open loop on the simulated robot; write the log."""
    from omni_toolbox.disturbances import parse_disturbance
    from omni_toolbox.identify import play, read_profile, write_log
    from omni_toolbox.identify.checks import check_voltages

    check_regular_input("PROFILE", profile)
    check_outputs(
        {"PROFILE": profile, "--plant-robot": plant_robot},
        {"--out": (out, (".csv",), "CSV file")},
        force=force,
    )
    refuse_existing("--out", out, force)
    plant = load_robot(plant_robot)
    loads = [parse_disturbance(token) for token in disturbances]
    voltages = read_profile(profile, n_wheels=plant.n_wheels)
    check_voltages([dataclasses.replace(voltages, name=str(profile))], plant, what="profile")
    log, counts = play(
        voltages.t,
        voltages.voltage,
        robot=plant,
        sensing=sensing,  # type: ignore[arg-type]
        disturbances=loads,
        seed=seed,
        with_pose=with_pose,
        with_currents=with_currents,
        current_noise=current_noise,
    )
    atomic_write(
        out,
        lambda path: write_log(
            path,
            log.t,
            log.voltage,
            counts=counts,
            wheel_angle=log.wheel_angle if counts is None else None,
            pose=log.pose,
            current=log.current,
        ),
        option="--out",
    )
    click.echo(f"played {log.n_samples} samples ({log.t[-1] - log.t[0]:.3g} s), {sensing} sensing")
    click.echo(f"wrote {out}")
