"""``omni-toolbox tune``: PD, PID and switching gains with python-control (``design.tune``).

Usage::

    omni-toolbox tune [--robot robot.toml]
        [--omega-n 10 --zeta 1 | --settling-time TS --overshoot PCT |
         --lqr-q Q_E,Q_DE --lqr-r R | --crossover WC --phase-margin PM]
        [--uncertainty unc.toml] [--sample-rate 1000] [--error-bound X,Y,THETA]
        [--out gains.toml] [--json]

One spec form, given whole, for every axis; none means ``--omega-n 10 --zeta 1``.
A partial or mixed spec, a bad file or a spec the sample rate cannot honour
is one line ``error: ...`` on stderr and exit status 2.

``--json`` prints one JSON object and nothing else. Its keys are documented
in :mod:`design.report`; at least ``kp``, ``kd``, ``rho``, ``phi``, ``delta``,
``kp_pid``, ``ki_pid``, ``kd_pid``, ``poles_continuous``, ``poles_discrete``
(``[re, im]`` pairs), ``phase_margin_deg`` (continuous PD loop;
``phase_margin_discrete_deg`` sampled with the delay), each a list over
x, y, theta, and ``sample_time`` (s).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from omni_toolbox.cli.options import load_robot, robot_option
from omni_toolbox.exceptions import InputFileError, SpecError

_FORMS = (
    ("poles", ("omega_n", "zeta")),
    ("transient", ("settling_time", "overshoot")),
    ("lqr", ("lqr_q", "lqr_r")),
    ("loop", ("crossover", "phase_margin")),
)


class _OneLineCommand(click.Command):
    """Click's usage errors become one-line ``error: ...`` messages, exit status 2."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        try:
            return super().parse_args(ctx, args)
        except click.UsageError as error:
            raise SpecError(error.format_message()) from None


def _option(name: str) -> str:
    return "--" + name.replace("_", "-")


def _floats(name: str, text: str, count: int) -> tuple[float, ...]:
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise SpecError(f"{_option(name)} must be {count} comma-separated numbers, got {text!r}")
    return values


def _spec(values: dict[str, Any]) -> Any:
    from design.specs import LoopSpec, LQRSpec, PoleSpec, TransientSpec

    given = [(form, names) for form, names in _FORMS if any(values[n] is not None for n in names)]
    if len(given) > 1:
        options = " and ".join(_option(names[0]) for _, names in given)
        raise SpecError(f"give one spec form, got {options}; see omni-toolbox tune --help")
    if not given:
        return PoleSpec(omega_n=10.0, zeta=1.0)
    form, names = given[0]
    missing = [n for n in names if values[n] is None]
    if missing:
        raise SpecError(
            f"{_option(names[0])} needs {_option(missing[0])}: give "
            f"{' and '.join(_option(n) for n in names)} together"
        )
    if form == "poles":
        return PoleSpec(omega_n=values["omega_n"], zeta=values["zeta"])
    if form == "transient":
        return TransientSpec(settling_time=values["settling_time"], overshoot=values["overshoot"])
    if form == "lqr":
        q_e, q_de = _floats("lqr_q", values["lqr_q"], 2)
        return LQRSpec(q_e=q_e, q_de=q_de, r=values["lqr_r"])
    return LoopSpec(crossover=values["crossover"], phase_margin=values["phase_margin"])


_HELP = __doc__.split("``--json``")[1] if __doc__ else ""


@click.command("tune", cls=_OneLineCommand, epilog="JSON (--json)" + _HELP)
@robot_option()
@click.option("--omega-n", type=float, default=None, help="Natural frequency, rad/s (with --zeta).")
@click.option("--zeta", type=float, default=None, help="Damping ratio (with --omega-n).")
@click.option(
    "--settling-time",
    type=float,
    default=None,
    help="2 % settling time of the error from e(0) = 1 at rest, s (with --overshoot).",
)
@click.option("--overshoot", type=float, default=None, help="Overshoot of that error, percent.")
@click.option("--lqr-q", default=None, help="LQR weights Q_E,Q_DE on e and e' (with --lqr-r).")
@click.option("--lqr-r", type=float, default=None, help="LQR weight on U.")
@click.option(
    "--crossover",
    type=float,
    default=None,
    help="Gain crossover of (K_d s + K_p)/s^2, rad/s (with --phase-margin).",
)
@click.option("--phase-margin", type=float, default=None, help="Phase margin, deg, in (0, 90).")
@click.option(
    "--uncertainty",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Uncertainty box as TOML (see examples/uncertainty.toml); default: the documented box.",
)
@click.option(
    "--sample-rate", type=float, default=1000.0, show_default=True, help="Controller rate, Hz."
)
@click.option(
    "--error-bound", default=None, help="Target ultimate error bounds X,Y,THETA in m, m, rad."
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the gains TOML here (read by simulate and export).",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object and nothing else.")
def command(
    robot: Path | None,
    uncertainty: Path | None,
    sample_rate: float,
    error_bound: str | None,
    out: Path | None,
    as_json: bool,
    **spec_values: Any,
) -> None:
    """Tune PD/PID gains and switching bounds with python-control.

    One spec form for every axis: --omega-n/--zeta, --settling-time/--overshoot,
    --lqr-q/--lqr-r or --crossover/--phase-margin (default --omega-n 10 --zeta 1).
    """
    from design.report import design_json, design_table
    from design.tune import tune
    from design.uncertainty import UncertaintySpec

    spec = _spec(spec_values)
    if not sample_rate > 0.0:
        raise SpecError(f"--sample-rate must be > 0 Hz, got {sample_rate!r}")
    box = (
        UncertaintySpec.default() if uncertainty is None else UncertaintySpec.from_toml(uncertainty)
    )
    bounds = None if error_bound is None else _floats("error_bound", error_bound, 3)
    design = tune(
        load_robot(robot),
        spec,
        uncertainty=box,
        sample_time=1.0 / sample_rate,
        error_bound=bounds,  # type: ignore[arg-type]
    )
    if out is not None:
        try:
            design.gains.to_toml(out)
        except OSError as error:
            raise InputFileError(f"{out}: cannot write the gains file ({error.strerror})") from None
    if as_json:
        click.echo(json.dumps(design_json(design)))
        return
    click.echo(design_table(design))
    if out is not None:
        click.echo(f"\ngains written to {out}")
