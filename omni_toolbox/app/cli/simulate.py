"""``omni-toolbox simulate``: PID, ISMC or classical SMC on the paper's line or circle.

Prints a metrics table (one column per controller); optionally writes the
samples as CSV and a figure in the layout of the paper's Figs. 4-7.

``--disturbance`` may be repeated (at most one of each kind)::

    constant:fx=1,fy=0,m=0           world force (N) and torque (N m)
    step:fx=2,fy=0,m=0,t=1           the same, switched on at t (s)
    sine:fx=0,fy=1.5,m=0,freq=2      times sin(2 pi freq t + phase), freq in Hz
    friction:viscous=0.5,coulomb=0.3 rim friction per wheel (N s/m, N), smooth tanh
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import click

from omni_toolbox import controllers as registry
from omni_toolbox.app.cli.options import (
    force_option,
    gains_option,
    load_gains,
    load_robot,
    options_named,
    robot_option,
)
from omni_toolbox.app.cli.start import start_options, started_case
from omni_toolbox.app.notes import certificate_note
from omni_toolbox.app.outputs import atomic_write, check_file_output, check_paths_distinct
from omni_toolbox.exceptions import OutputPathError, ParameterError

__all__ = ["command"]


PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".eps")
"""Figure formats ``--plot`` writes (by its suffix)."""
_FIELDS = {"duration": "--duration", "cutoff_hz": "--cutoff"}
"""Library parameter names in messages, as the options the user typed."""


@click.command("simulate")
@click.option(
    "--scenario", type=click.Choice(["line", "circle"]), required=True, help="The paper's path."
)
@click.option(
    "--controller",
    "controllers",
    type=click.Choice(registry.names()),
    multiple=True,
    help="Controller to simulate; repeat to compare. Default: pid and ismc.",
)
@robot_option(help_text="Nominal robot (TOML) the controller uses; default: built-in robot.")
@robot_option("--plant-robot", help_text="True robot (TOML) of the plant; default: --robot.")
@gains_option("Gains TOML (omni-toolbox tune); default: the documented default gains.")
@click.option(
    "--sensing",
    type=click.Choice(["ideal", "encoder"]),
    default="ideal",
    show_default=True,
    help="ideal: the true state; encoder: quantised counts, odometry, a velocity estimate.",
)
@click.option(
    "--velocity-estimate",
    type=click.Choice(["filter", "observer"]),
    default="filter",
    show_default=True,
    help="With encoder sensing: low-pass filtered difference or model-based observer.",
)
@click.option(
    "--cutoff",
    type=float,
    default=20.0,
    show_default=True,
    help="Filter cutoff / observer bandwidth, Hz.",
)
@click.option(
    "--disturbance",
    "disturbances",
    multiple=True,
    help="Repeatable: constant:fx=1,fy=0,m=0 | step:fx=2,t=1 | sine:fy=1.5,freq=2[,phase=0] | "
    "friction:viscous=0.5,coulomb=0.3[,speed=0.01]; world-frame N, N, N m; t in s, freq in Hz; "
    "viscous in N s/m and coulomb in N per wheel rim.",
)
@click.option("--duration", type=float, default=None, help="s; default: the scenario's 4 s.")
@click.option(
    "--sample-rate",
    type=float,
    default=None,
    help="Controller rate, Hz; default: the gains' (1000).",
)
@click.option("--no-anti-windup", is_flag=True, help="Turn off anti-windup of the integrals.")
@click.option(
    "--csv",
    "csv_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the samples, one row per sample per controller (README: CSV columns).",
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the figure in the layout of the paper's Figs. 4-7 (.png, .pdf, .svg).",
)
@start_options("step")
@force_option
def command(
    scenario: str,
    controllers: Sequence[str],
    robot: Path | None,
    plant_robot: Path | None,
    gains_path: Path | None,
    sensing: str,
    velocity_estimate: str,
    cutoff: float,
    disturbances: Sequence[str],
    duration: float | None,
    sample_rate: float | None,
    no_anti_windup: bool,
    csv_path: Path | None,
    plot_path: Path | None,
    start: str,
    join_time: str | None,
    force: bool,
) -> None:
    """Simulate PID, ISMC or SMC on the paper's scenarios; print metrics.

    --start shaped: the reference starts at the robot, at rest, and joins the path by the
    gains' recorded join time (or --join-time, or the design.start rule).
    """
    from omni_toolbox.disturbances import parse_disturbance
    from omni_toolbox.gains import Gains
    from omni_toolbox.metrics import compute_metrics, metrics_table, pd_settling_time, peak_after
    from omni_toolbox.sensing import EncoderSensing, IdealSensing
    from omni_toolbox.simulate import boundary_layer_ratio, simulate, write_csv

    check_paths_distinct(
        {"--robot": robot, "--plant-robot": plant_robot, "--gains": gains_path},
        {"--csv": csv_path, "--plot": plot_path},
    )
    check_file_output("--csv", csv_path, suffixes=(".csv",), kind="CSV file", force=force)
    if plot_path is not None and plot_path.suffix.lower() not in PLOT_SUFFIXES:
        raise OutputPathError(
            f"--plot {plot_path}: must end in one of {', '.join(PLOT_SUFFIXES)}, "
            f"got {plot_path.suffix!r}"
        )
    check_file_output("--plot", plot_path, suffixes=PLOT_SUFFIXES, kind="figure", force=force)
    nominal = load_robot(robot)
    plant = nominal if plant_robot is None else load_robot(plant_robot)
    if sample_rate is not None and not (sample_rate > 0 and sample_rate < float("inf")):
        raise ParameterError(f"--sample-rate must be a finite number > 0 Hz, got {sample_rate!r}")
    if gains_path is None:
        gains = Gains.default(sample_time=1e-3 if sample_rate is None else 1.0 / sample_rate)
    else:
        gains = load_gains(gains_path, nominal)
        note = certificate_note(gains)
        if note is not None:
            click.echo(note, err=True)
    sample_time = gains.sample_time if sample_rate is None else 1.0 / sample_rate
    if abs(sample_time - gains.sample_time) > 1e-12 * gains.sample_time:
        click.echo(
            f"note: the gains were designed for T_s = {gains.sample_time:g} s; "
            f"simulating at T_s = {sample_time:g} s with them unchanged",
            err=True,
        )
    for axis, ratio in zip(
        ("x", "y", "theta"), boundary_layer_ratio(gains, sample_time), strict=True
    ):
        if ratio >= 2.0:
            click.echo(
                f"warning: the boundary layer on {axis} is unstable at this sample rate: "
                f"T_s rho / Phi = {ratio:.3g} >= 2 (docs/paper_equations.md); "
                "raise the rate or Phi",
                err=True,
            )
    if sensing == "encoder" and cutoff >= 0.5 / sample_time:
        raise ParameterError(
            f"--cutoff must be below the Nyquist frequency {0.5 / sample_time:g} Hz of the "
            f"controller rate, got {cutoff:g} Hz"
        )
    with options_named(_FIELDS):
        if sensing == "encoder":
            sensor: EncoderSensing | IdealSensing = EncoderSensing(
                cutoff_hz=cutoff,
                velocity=velocity_estimate,  # type: ignore[arg-type]
            )
        else:
            sensor = IdealSensing()
        loads = [parse_disturbance(token) for token in disturbances]
        kinds = [token.partition(":")[0].strip().lower() for token in disturbances]
        repeated = next((kind for kind in kinds if kinds.count(kind) > 1), None)
        if repeated is not None:
            given = " ".join(f"--disturbance {t}" for t in disturbances if t.startswith(repeated))
            raise ParameterError(
                f"--disturbance: at most one {repeated} load may be given, got {given}"
            )
        chosen = list(dict.fromkeys(controllers)) or [registry.BASELINE.name, registry.ISMC.name]
        case, notes = started_case(scenario, start, join_time, gains, nominal)
        for line in notes:
            click.echo(line, err=True)
        runs = [
            simulate(
                kind,  # type: ignore[arg-type]
                case,
                robot=nominal,
                plant_robot=plant,
                gains=gains,
                sensing=sensor,
                disturbances=loads,
                duration=duration,
                sample_time=sample_time,
                anti_windup=not no_anti_windup,
            )
            for kind in chosen
        ]
    table = [
        (run.controller, compute_metrics(run.t, run.error, run.voltage, run.voltage_limit))
        for run in runs
    ]
    started = "" if start == "step" else ", shaped start"
    click.echo(f"scenario {scenario}{started}, {sensing} sensing, T_s = {sample_time:g} s")
    # The transient ends, as in the report, at the PD design's 2 % settling time.
    ends = [
        pd_settling_time(kp, kd)
        for kp, kd in zip(gains.column("kp"), gains.column("kd"), strict=True)
    ]
    peaks = [peak_after(run.t, run.error, ends) for run in runs]
    click.echo(metrics_table(table, peaks=peaks, transient_end=ends))
    if csv_path is not None:
        atomic_write(csv_path, lambda path: write_csv(runs, path), option="--csv")
        click.echo(f"wrote {csv_path}")
    if plot_path is not None:
        from omni_toolbox.plotting import plot_tracking

        title = f"{scenario}: " + " vs ".join(chosen)
        atomic_write(
            plot_path, lambda path: plot_tracking(runs, path, title=title), option="--plot"
        )
        click.echo(f"wrote {plot_path}")
