"""``omni-toolbox excite``: a per-wheel voltage profile for identification.

Usage::

    omni-toolbox excite [--robot R] --duration S [--amplitude V] [--kind multisine|prbs]
        [--max-travel M] [--seed N] [--sample-rate HZ] --out excite.csv [--force]

Writes CSV ``t,u_1,...,u_n`` at the sample rate and prints the amplitude, the
frequency band and the travel predicted on the nominal robot. ``--out`` is
checked before the work by the rules of every command (``app.outputs``): not
the robot file, not a link, a device or a folder; and an existing file is never
replaced without ``--force`` (:func:`refuse_existing`: a profile cannot say who
wrote it, so every existing file counts as the user's); it is written to a
temporary name and renamed into place.
At least :data:`~omni_toolbox.identify.logs.MIN_SAMPLES` (200, the fewest a log for
``identify`` may have) and at most :data:`MAX_SAMPLES` samples (``--duration`` times
``--sample-rate``).
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from omni_toolbox.app.cli.options import check_sample_rate, load_robot, robot_option
from omni_toolbox.app.outputs import atomic_write, check_outputs
from omni_toolbox.exceptions import OutputConflictError, ParameterError, WorkLimitError
from omni_toolbox.identify.logs import MIN_SAMPLES

__all__ = ["MAX_SAMPLES", "command", "refuse_existing", "replace_option"]

MAX_SAMPLES = 1_000_000
"""Most samples of one profile: 1000 s at 1 kHz, a 40 MB CSV and about 40 s of CPU."""


def refuse_existing(option: str, path: Path, force: bool) -> None:
    """Raise :class:`OutputConflictError` when ``path`` exists and ``force`` is not given."""
    if not force and (path.exists() or path.is_symlink()):
        raise OutputConflictError(
            f"{option} {path}: exists; give --force to replace it, or choose another name"
        )


replace_option = click.option(
    "--force",
    is_flag=True,
    help="Replace an existing --out file (never an input of the command); without it an "
    "existing file is never replaced.",
)
"""The ``--force`` of ``excite`` and ``play``: any existing ``--out`` is the user's."""


@click.command("excite")
@robot_option(help_text="Nominal robot (TOML): voltage limit and poles; default: built-in robot.")
@click.option(
    "--duration",
    type=float,
    required=True,
    help="Length of the profile, s (at least 200 samples at --sample-rate).",
)
@click.option(
    "--amplitude",
    type=float,
    default=None,
    help="Peak voltage per wheel, V; default half the voltage limit "
    "(lowered to keep --max-travel).",
)
@click.option(
    "--kind", type=click.Choice(["multisine", "prbs"]), default="multisine", show_default=True
)
@click.option(
    "--max-travel",
    type=float,
    default=0.5,
    show_default=True,
    help="Largest distance from the start on the nominal robot, m.",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--sample-rate", type=float, default=1000.0, show_default=True, help="Hz.")
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="CSV to write (t,u_1,...,u_n).",
)
@replace_option
def command(
    robot: Path | None,
    duration: float,
    amplitude: float | None,
    kind: str,
    max_travel: float,
    seed: int,
    sample_rate: float,
    out: Path,
    force: bool,
) -> None:
    """Design a voltage profile that excites every body axis within a travel limit."""
    from omni_toolbox.identify import design_excitation, write_log

    check_outputs({"--robot": robot}, {"--out": (out, (".csv",), "CSV file")}, force=force)
    refuse_existing("--out", out, force)
    rate = check_sample_rate(sample_rate)
    if math.isfinite(duration) and duration * rate < MIN_SAMPLES:
        raise ParameterError(
            f"--duration {duration:g} s at --sample-rate {rate:g} Hz gives "
            f"{max(int(duration * rate), 0)} samples; identify needs at least {MIN_SAMPLES} "
            f"(--duration >= {MIN_SAMPLES / rate:g} s at this rate)"
        )
    if math.isfinite(duration) and duration * rate > MAX_SAMPLES:
        raise WorkLimitError(
            f"--duration {duration:g} s at --sample-rate {rate:g} Hz is"
            f" {duration * rate:,.0f} samples; at most {MAX_SAMPLES:,} (a shorter --duration"
            " or a lower --sample-rate)"
        )
    nominal = load_robot(robot)
    excitation = design_excitation(
        nominal,
        duration=duration,
        amplitude=amplitude,
        kind=kind,  # type: ignore[arg-type]
        max_travel=max_travel,
        sample_rate=rate,
        seed=seed,
    )
    atomic_write(
        out, lambda path: write_log(path, excitation.t, excitation.voltage), option="--out"
    )
    low, high = excitation.band
    click.echo(
        f"{kind}: {len(excitation.t)} samples at {sample_rate:g} Hz, amplitude "
        f"{excitation.amplitude:.3g} V (limit {nominal.voltage_limit:g} V)"
    )
    click.echo(f"band (90 % of the power): {low:.3g} - {high:.3g} Hz")
    click.echo(
        f"predicted travel on the nominal robot: {excitation.predicted_travel:.3g} m "
        f"(max {max_travel:g} m), heading change up to {excitation.predicted_rotation:.3g} rad"
    )
    click.echo(f"wrote {out}")
