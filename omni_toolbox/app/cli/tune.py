"""``omni-toolbox tune``: PD, PID and switching gains with python-control (``design.tune``).

Usage::

    omni-toolbox tune [--robot robot.toml]
        [--omega-n 10 --zeta 1 | --settling-time TS --overshoot PCT |
         --lqr-q Q_E,Q_DE --lqr-r R | --crossover WC --phase-margin PM]
        [--uncertainty unc.toml] [--sample-rate 1000] [--error-bound X,Y,THETA]
        [--bound auto|voltage|layer] [--allow-saturation]
        [--out gains.toml] [--json]

One spec form for every axis; none means ``--omega-n 10 --zeta 1``, and ``--omega-n`` alone
means ``--zeta 1``.
A partial or mixed spec, a bad file or a spec the sample rate cannot honour
is one line ``error: ...`` on stderr and exit status 2.

What is certified (``design.tune``): the design is for the paper's line and
circle, each from its initial pose. It is certified when no wheel needs more
than ``voltage_limit`` there, for every plant of the uncertainty box and every
load within its bounds: then, with ideal sensing, ``|s| <= Phi`` at every
sample and the error ends within ``error_bound``. Otherwise ``tune`` exits 2
naming the wheel, the volts needed and available and what would fix it;
``--allow-saturation`` writes the gains anyway, marked ``certified = false``.

``--json`` prints one JSON object and nothing else (full table in
:mod:`design.report`). Per-axis values are lists over x, y, theta; complex
poles are [re, im] pairs; infinite margins are null. Keys:

  sample_time             T_s, s (one number); axes: ["x", "y", "theta"]
  kp, kd                  PD gains, eq. (47), 1/s^2, 1/s
  rho, phi                switching gain and boundary layer, eq. (52)
  certified               true when the certificate holds (see above)
  certificate             one line: what is certified, or why not
  bound_used, bound_method   "voltage" or "layer", the bound rho is sized
                          from; bound_reason: why (--bound, or what auto
                          tried: the first that certifies); rejected:
                          [[bound, reason], ...] tried and not used
  authority               acceleration the drives give per axis at rest at
                          full voltage (m/s^2, m/s^2, rad/s^2); demand: the
                          largest the law may ask, same units
  voltage_needed          worst-case |u| per wheel (a list over wheels), V;
                          voltage_limit: the drives' limit, V
  scenarios, initial_error   design scenarios and largest |e(0)| (m, m, rad)
  delta                   perturbation bound used, eq. (51)
  delta_voltage           bound over the voltage range; delta_damping,
                          delta_input, delta_load: its three parts;
                          delta_corners: largest |d| at the box corners
  delta_layer             boundary-layer bound: kappa / T_s times surface_bound
                          (null unless the layer bound is used)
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
  error_bound             ||h||_1 Phi: what |s| <= Phi alone allows from rest (a
                          comparison figure, not what is certified)
  steady_residual         the PD transient from e(0) left in the last second
  steady_error_bound      proven |e| over the last second, every plant of the box
  error_peak_bound        proven |e(t)| over the whole scenarios
  surface_bound           proven |s_k|; surface_known: its centre-plant part
  timing                  the timing the proof covers; plant_cells: [xy, theta]
  error_bound_peak        Phi / K_d (sinusoidal peak gain)
  kappa, kappa_effective  T_s rho / Phi, and times the largest gain ratio
  velocity_envelope       bound of |P_w'| used for delta; voltage: V covered
  input_gain_ratio        [min, max] of the real over the nominal input gain
  pid, equivalent_pid     objects: kp, ki, kd and the loop keys above for the
                          PID and for the ISMC inside its boundary layer
  spec, uncertainty       provenance
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from omni_toolbox.app.cli.options import (
    bound_option,
    check_sample_rate,
    float_list,
    force_option,
    load_robot,
    load_uncertainty,
    parse_spec,
    parse_velocity_envelope,
    robot_option,
    spec_options,
    uncertainty_option,
    velocity_envelope_option,
)
from omni_toolbox.app.outputs import (
    atomic_write,
    check_file_output,
    check_paths_distinct,
    to_json,
)

_KEYS = __doc__.split("Keys:\n")[1] if __doc__ else ""
# "\b" keeps click from re-wrapping the key table (one paragraph, no blank lines).
_EPILOG = "\b\nJSON keys (--json):\n" + _KEYS.strip("\n")


@click.command("tune", epilog=_EPILOG)
@robot_option()
@spec_options
@uncertainty_option
@click.option(
    "--sample-rate", type=float, default=1000.0, show_default=True, help="Controller rate, Hz."
)
@click.option(
    "--error-bound", default=None, help="Target ultimate error bounds X,Y,THETA in m, m, rad."
)
@bound_option
@velocity_envelope_option
@click.option(
    "--allow-saturation",
    is_flag=True,
    help="Write gains whose drives would saturate, marked not certified, instead of exit 2.",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the gains TOML here (read by simulate and export).",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object and nothing else.")
def command(
    robot: Path | None,
    uncertainty: Path | None,
    sample_rate: float,
    error_bound: str | None,
    bound: str,
    velocity_envelope: str | None,
    allow_saturation: bool,
    out: Path | None,
    force: bool,
    as_json: bool,
    **spec_values: Any,
) -> None:
    """Tune PD/PID gains and switching bounds with python-control.

    One spec form for every axis: --omega-n/--zeta, --settling-time/--overshoot,
    --lqr-q/--lqr-r or --crossover/--phase-margin (default --omega-n 10 --zeta 1;
    --omega-n alone means --zeta 1).

    Certified: when no wheel needs more than voltage_limit on the paper's line and
    circle from their initial poses, for every plant of the uncertainty box and every
    load within its bounds; then, with ideal sensing, |s| <= Phi at every sample and
    the error ends within error_bound. Otherwise exit 2 naming the wheel, the volts
    and the fix; --allow-saturation writes the gains marked not certified.
    """
    from design.report import design_json, design_table
    from design.tune import tune

    spec = parse_spec(spec_values, command="tune")
    check_sample_rate(sample_rate)
    bounds = None if error_bound is None else float_list("error_bound", error_bound, 3)
    check_paths_distinct({"--robot": robot, "--uncertainty": uncertainty}, {"--out": out})
    check_file_output("--out", out, suffixes=(".toml",), kind="TOML file", force=force)
    design = tune(
        load_robot(robot),
        spec,
        uncertainty=load_uncertainty(uncertainty),
        sample_time=1.0 / sample_rate,
        error_bound=bounds,  # type: ignore[arg-type]
        bound=bound,  # type: ignore[arg-type]
        velocity_envelope=parse_velocity_envelope(velocity_envelope),
        allow_saturation=allow_saturation,
    )
    if out is not None:
        atomic_write(out, design.gains.to_toml, option="--out")
    if as_json:
        click.echo(to_json(design_json(design)))
        return
    click.echo(design_table(design))
    if out is not None:
        click.echo(f"\ngains written to {out}")
