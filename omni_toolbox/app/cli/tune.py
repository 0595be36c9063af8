"""``omni-toolbox tune``: PD, PID and switching gains with python-control (``design.tune``).

Usage::

    omni-toolbox tune [--robot robot.toml]
        [--omega-n 10 --zeta 1 | --settling-time TS --overshoot PCT |
         --lqr-q Q_E,Q_DE --lqr-r R | --crossover WC --phase-margin PM]
        [--uncertainty unc.toml] [--sample-rate 1000] [--error-bound X,Y,THETA]
        [--bound auto|voltage|layer] [--allow-saturation] [--fastest]
        [--scenario line|circle|waypoints.csv ...] [--start step|shaped [--join-time S]]
        [--out gains.toml] [--json]

One spec form for every axis; none means ``--omega-n 10 --zeta 1``, and ``--omega-n`` alone
means ``--zeta 1``.
A partial or mixed spec, a bad file or a spec the sample rate cannot honour
is one line ``error: ...`` on stderr and exit status 2.

What is certified (``design.tune``, ``docs/certificate.md``): the design is for
the design scenarios (``--scenario``, repeatable: ``line``, ``circle`` or a
waypoints CSV with columns ``t,x,y,theta``, started on its first waypoint; default
the paper's line and circle, each from its initial pose). For every plant of the
uncertainty box, every load within its bounds, ideal sensing and no computation
delay, the sampled-data proof bounds ``|s_k|``, the error and every wheel's voltage;
the design is certified when its ``Phi`` holds the first and no wheel needs more than
``voltage_limit``. Otherwise ``tune`` exits 2 naming the wheel, the volts needed and
available, and one command that certifies (the ``--fastest`` result), or why none
does; ``--allow-saturation`` writes the gains anyway, marked ``certified = false``.

``--fastest`` searches the bandwidth (``--omega-n`` with the given ``--zeta``, or
``--settling-time`` with the given ``--overshoot``) for the fastest design that
certifies (``design.search``), prints the search (each speed tried and why it is
refused) and writes the design found like any other; ``spec.omega_n`` holds it.

``--start shaped`` designs for a reference that starts at the robot's initial pose, at
rest, and joins each scenario's path C2 by a join time the design chooses (the
shortest whose reference needs at most half the voltage limit, ``design.start``) or
``--join-time`` gives; the certificate covers the join, and the gains record it
(``[spec] start``, ``join_time``) for ``simulate --start shaped``.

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
  start, join_time        "step" or "shaped"; the join time per scenario, s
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
    options_named,
    parse_spec,
    parse_velocity_envelope,
    robot_option,
    spec_options,
    uncertainty_option,
    velocity_envelope_option,
)
from omni_toolbox.app.cli.start import parse_join_time, start_options
from omni_toolbox.app.outputs import (
    atomic_write,
    check_file_output,
    check_paths_distinct,
    to_json,
)
from omni_toolbox.exceptions import InputFileError, SpecError

_KEYS = __doc__.split("Keys:\n")[1] if __doc__ else ""
# "\b" keeps click from re-wrapping the key table (one paragraph, no blank lines).
_EPILOG = "\b\nJSON keys (--json):\n" + _KEYS.strip("\n")


scenario_option = click.option(
    "--scenario",
    "scenarios",
    multiple=True,
    help="A design scenario: line, circle or a waypoints CSV (t,x,y,theta); repeatable. "
    "Default: line and circle.",
)
"""``--scenario`` (repeatable) of tune and design: :func:`scenarios_given` reads it."""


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
@click.option(
    "--fastest",
    is_flag=True,
    help="Search the bandwidth for the fastest design that certifies (keeps --zeta/--overshoot).",
)
@scenario_option
@start_options("step")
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
    fastest: bool,
    scenarios: tuple[str, ...],
    start: str,
    join_time: str | None,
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
    from design.search import describe
    from design.search import fastest as search_fastest
    from design.tune import REMEDY, NotCertifiedError, tune

    spec = _spec(spec_values, fastest)
    check_sample_rate(sample_rate)
    bounds = None if error_bound is None else float_list("error_bound", error_bound, 3)
    check_paths_distinct({"--robot": robot, "--uncertainty": uncertainty}, {"--out": out})
    check_file_output("--out", out, suffixes=(".toml",), kind="TOML file", force=force)
    options: dict[str, Any] = dict(
        robot=load_robot(robot),
        uncertainty=load_uncertainty(uncertainty),
        sample_time=1.0 / sample_rate,
        error_bound=bounds,
        bound=bound,
        velocity_envelope=parse_velocity_envelope(velocity_envelope),
        scenarios=scenarios_given(scenarios),
        start=start,
        join_time=_join(parse_join_time(join_time, start)),
    )
    search: list[str] = []
    if fastest and allow_saturation:
        raise SpecError("--fastest searches for a certified design: leave out --allow-saturation")
    with options_named({"join_time": "--join-time"}):
        if fastest:
            found = search_fastest(spec, **options)
            design = found.design
            search = ["Search (--fastest):", *describe(found)]
        else:
            try:
                design = tune(spec=spec, allow_saturation=allow_saturation, **options)
            except NotCertifiedError as error:
                if not error.proof:  # no bandwidth can help: the proof does not apply
                    raise SpecError(str(error)) from None
                # The generic remedies give way to one computed to work (or why none does).
                reasons = str(error).removesuffix(f"; {REMEDY}")
                raise SpecError(f"{reasons}; {_fix(spec, options)}") from None
    if out is not None:
        atomic_write(out, design.gains.to_toml, option="--out")
    if as_json:
        data = design_json(design)
        if fastest:
            data["search"] = [
                {"spec": step.spec.to_dict(), "certified": step.certified, "reason": step.reason}
                for step in found.steps
            ]
        click.echo(to_json(data))
        return
    click.echo(design_table(design))
    if search:
        click.echo("\n" + "\n".join(search))
    if out is not None:
        click.echo(f"\ngains written to {out}")


def _spec(values: dict[str, Any], fastest: bool) -> Any:
    """The spec the options give; with ``--fastest`` its speed is searched, so not given."""
    if not fastest:
        return parse_spec(values, command="tune")
    for name in ("omega_n", "settling_time"):
        if values[name] is not None:
            flag = "--" + name.replace("_", "-")
            raise SpecError(f"--fastest searches {flag}: leave it out (give --zeta or --overshoot)")
    if values["overshoot"] is not None:
        return parse_spec({**values, "settling_time": 1.0}, command="tune")
    return parse_spec({**values, "omega_n": 1.0}, command="tune")


def scenarios_given(names: tuple[str, ...]) -> Any:
    """``--scenario`` values: names of the paper's scenarios or waypoint CSV files."""
    from design.tune import DEFAULT_SCENARIOS
    from omni_toolbox.scenarios import SCENARIOS, Scenario
    from omni_toolbox.trajectories import Waypoints

    if not names:
        return DEFAULT_SCENARIOS
    chosen: list[Any] = []
    for name in names:
        if name in SCENARIOS:
            chosen.append(name)
            continue
        path = Path(name)
        if path.suffix.lower() != ".csv" or not path.is_file():
            raise InputFileError(
                f"--scenario {name}: expected line, circle or a waypoints CSV file (t,x,y,theta)"
            )
        path_waypoints = Waypoints.from_csv(path)
        start = tuple(float(v) for v in path_waypoints.poses[0])
        # At rest on its first waypoint; over the path and at least one second.
        duration = max(float(path_waypoints.times[-1]), 1.0)
        chosen.append(Scenario(path.name, path_waypoints, start, duration))  # type: ignore[arg-type]
    return chosen


def _join(values: tuple[float, ...] | None) -> float | tuple[float, ...] | None:
    """``--join-time``: one value for every scenario, or one per scenario."""
    if values is not None and len(values) == 1:
        return values[0]
    return values


def _fix(spec: Any, options: dict[str, Any]) -> str:
    """One command that certifies: ``--start shaped`` or the ``--fastest`` result, or why none.

    The shaped start is tried first at the same spec (one proof): it keeps the bandwidth.
    """
    from design.search import fastest as search
    from design.search import steps_to_reach
    from design.specs import PoleSpec, TransientSpec
    from design.tune import certifies

    if options.get("start") == "step":
        shaped = {**options, "start": "shaped", "join_time": None}
        if certifies(spec, **shaped)[0]:
            return "the same command with --start shaped certifies (the reference joins the path)"
    if not isinstance(spec, PoleSpec | TransientSpec):
        return "a pole or settling-time spec with --fastest finds the fastest that certifies"
    try:
        # Up to the refused speed, and down to omega_n 0.25 rad/s: a few proofs, not a sweep.
        found = search(spec, steps=steps_to_reach(spec), **options)
    except SpecError as error:
        return f"{error}; --allow-saturation writes the gains, marked not certified"
    value = found.design.gains.spec
    if isinstance(spec, PoleSpec):
        given = f"--omega-n {value['omega_n']:.4g} --zeta {value['zeta']:g}"
    else:
        given = f"--settling-time {value['settling_time']:.4g} --overshoot {spec.overshoot:g}"
    return f"the same command with {given} certifies (what --fastest finds)"
