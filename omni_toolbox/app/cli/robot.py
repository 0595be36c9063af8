"""``omni-toolbox robot``: show a robot's parameters and its numeric model, eq. (9)."""

from __future__ import annotations

import math
from pathlib import Path

import click
import numpy as np

from omni_toolbox import model
from omni_toolbox.app.cli.options import load_robot, robot_option
from omni_toolbox.exceptions import ParameterError


@click.command("robot")
@robot_option()
@click.option(
    "--theta", type=float, default=0.0, show_default=True, help="Heading for B_w(theta), deg."
)
def command(robot: Path | None, theta: float) -> None:
    """Show a robot's parameters and its numeric model, eq. (9)."""
    if not math.isfinite(theta):
        raise ParameterError(f"--theta must be a finite angle in deg, got {theta!r}")
    params = load_robot(robot)
    click.echo("Robot parameters (SI):")
    for name, value in params.to_dict().items():
        click.echo(f"  {name:<20} {value}")
    heading = math.radians(theta)
    damping, input_matrix = model.dynamics_matrices(params, heading)
    with np.printoptions(precision=5, suppress=True):
        click.echo("\n(9) P_w'' = A_w P_w' + B_w(theta) U_C")
        click.echo(f"A_w [1/s] =\n{damping}")
        click.echo(f"B_w({theta:g} deg) [(m/s^2)/V, (rad/s^2)/V] =\n{input_matrix}")
    try:
        coeffs = model.coefficients(params)
    except ParameterError:
        return  # not a symmetric three-wheel layout: no closed form to show
    click.echo(
        f"\nclosed form: a_1 = {coeffs.a_1:.6g} 1/s, a_2 = {coeffs.a_2:.6g} 1/s, "
        f"b_1 = {coeffs.b_1:.6g} (m/s^2)/V, b_2 = {coeffs.b_2:.6g} (rad/s^2)/V"
    )
