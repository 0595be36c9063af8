"""``omni-toolbox tune``: PD, PID and switching gains with python-control (``design.tune``).

Usage::

    omni-toolbox tune [--robot robot.toml]
        [--omega-n 10 --zeta 1 | --settling-time TS --overshoot PCT |
         --lqr-q Q_E,Q_DE --lqr-r R | --crossover WC --phase-margin PM]
        [--uncertainty unc.toml] [--sample-rate 1000] [--error-bound X,Y,THETA]
        [--bound voltage|layer]
        [--out gains.toml] [--json]

One spec form, given whole, for every axis; none means ``--omega-n 10 --zeta 1``.
A partial or mixed spec, a bad file or a spec the sample rate cannot honour
is one line ``error: ...`` on stderr and exit status 2.

``--json`` prints one JSON object and nothing else (full table in
:mod:`design.report`). Per-axis values are lists over x, y, theta; complex
poles are [re, im] pairs; infinite margins are null. Keys:

  sample_time             T_s, s (one number); axes: ["x", "y", "theta"]
  kp, kd                  PD gains, eq. (47), 1/s^2, 1/s
  rho, phi                switching gain and boundary layer, eq. (52)
  delta                   perturbation bound used, eq. (51); bound_method:
                          "voltage" or "layer" (--bound)
  delta_voltage           bound over the voltage range; delta_damping,
                          delta_input, delta_load: its three parts;
                          delta_corners: largest |d| at the box corners
  delta_layer, layer_w0_bound, layer_gain   boundary-layer bound, max |w_0|,
                          max ||T||_1 (null unless --bound layer)
  kp_pid, ki_pid, kd_pid  comparison PID, eq. (36)
  poles_continuous        PD closed-loop poles, s-plane
  poles_discrete          the same sampled with one sample of delay, z-plane
  damping_continuous, damping_discrete   damping ratios of those poles
  settling_time, overshoot_percent       error from e(0) = 1 at rest (2 %, %);
  settling_time_discrete, overshoot_discrete_percent   the same, sampled
  gain_margin, gain_margin_lower, phase_margin_deg, crossover   PD loop,
                          continuous (factor, factor, deg, rad/s)
  gain_margin_discrete, gain_margin_lower_discrete,
  phase_margin_discrete_deg, crossover_discrete   the same, sampled + delay
  bandwidth               -3 dB bandwidth of the PD closed loop, rad/s
  error_bound             ||h||_1 Phi, bound of |e| from rest on the reference
  error_bound_peak        Phi / K_d (sinusoidal peak gain)
  kappa, kappa_effective  T_s rho / Phi, and times the largest gain ratio
  velocity_envelope       bound of |P_w'| used for delta; voltage: V covered
  input_gain_ratio        [min, max] of the real over the nominal input gain
  pid, equivalent_pid     objects: kp, ki, kd and the loop keys above for the
                          PID and for the ISMC inside its boundary layer
  spec, uncertainty       provenance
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


_KEYS = __doc__.split("Keys:\n")[1] if __doc__ else ""
# "\b" keeps click from re-wrapping the key table (one paragraph, no blank lines).
_EPILOG = "\b\nJSON keys (--json):\n" + _KEYS.strip("\n")


@click.command("tune", cls=_OneLineCommand, epilog=_EPILOG)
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
    "--bound",
    type=click.Choice(["voltage", "layer"]),
    default="voltage",
    show_default=True,
    help="delta over the whole voltage range, or the tighter boundary-layer bound "
    "(symmetric three-wheel robots; see design.layer).",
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
    bound: str,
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
        bound=bound,  # type: ignore[arg-type]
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
