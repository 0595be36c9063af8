"""The design report as one JSON-ready dict (:func:`design_json`) and as a text table.

JSON keys (every per-axis value is a list over ``x, y, theta``; complex poles
are ``[re, im]`` pairs; infinite margins are ``null``):

=============================  ==================================================================
``sample_time``                ``T_s``, s (a number, not a list)
``axes``                       ``["x", "y", "theta"]``
``kp``, ``kd``                 PD gains of eq. (47), 1/s^2, 1/s
``rho``, ``phi``               switching gain (m/s^2, rad/s^2), boundary layer (m/s, rad/s), (52)
``delta``                      perturbation bound of eq. (51) used for ``rho`` (by ``bound_method``)
``bound_method``               ``"voltage"`` (:mod:`design.perturbation`) or ``"layer"``
                               (:mod:`design.layer`)
``delta_voltage``              the voltage-range bound (:mod:`design.perturbation`), always
``delta_corners``              largest ``|d|`` at the box corners (lower bound of the supremum)
``delta_damping``,             the parts of ``delta_voltage``: ``(A_hat - A) P'``,
``delta_input``, ``delta_load`` ``(B_hat - B) U_C``, ``H F``
``delta_layer``                the boundary-layer bound ``kappa / T_s`` times ``surface_bound``
                               (:mod:`design.layer`); ``null`` unless ``bound_method`` is
                               ``"layer"``
``kp_pid``, ``ki_pid``,        the comparison PID of eq. (36), 1/s^2, 1/s^3, 1/s
``kd_pid``
``poles_continuous``,          closed-loop poles of the PD loop, continuous and sampled with the
``poles_discrete``             delay (z-plane; three: the delay adds one)
``damping_continuous``,        damping ratios of those poles (``control.damp``)
``damping_discrete``
``settling_time``,             2 % settling time (s) and overshoot (%) of ``e`` from ``e(0) = 1`` at
``overshoot_percent``          rest, continuous
``settling_time_discrete``,    the same, sampled with the delay
``overshoot_discrete_percent``
``gain_margin``,               PD loop ``(K_d s + K_p)/s^2``: gain margin (factor), phase margin
``phase_margin_deg``,          (deg), gain crossover (rad/s), continuous
``crossover``
``gain_margin_discrete``,      the same, sampled at ``T_s`` with one sample of delay
``phase_margin_discrete_deg``,
``crossover_discrete``
``gain_margin_lower``,         gain-reduction margins (0: none; PD loops have none), continuous and
``gain_margin_lower_discrete`` sampled
``bandwidth``                  -3 dB bandwidth of the PD closed loop, rad/s
``error_bound``                ``||h||_1 Phi``: what ``|s| <= Phi`` alone allows of ``|e|`` from
                               rest on the reference, m, rad (a comparison figure: it counts an
                               ``s`` that alternates sign at will, and no initial error; not
                               what is certified, see ``steady_error_bound``)
``error_bound_peak``           ``Phi / K_d`` (sinusoidal peak gain), m or rad
``kappa``, ``kappa_effective`` ``T_s rho / Phi`` and that times the largest input-gain ratio
``velocity_envelope``          bound of ``|P_w'|`` used for ``delta``, m/s, rad/s
``voltage``                    voltage range ``delta`` covers, V (a number)
``input_gain_ratio``           ``[min, max]`` of ``beta / beta_hat`` over the box
``pid``, ``equivalent_pid``    objects for the PID and the ISMC inside its boundary layer: ``kp``,
                               ``ki``, ``kd`` and the loop keys above (``poles_*``, ``damping_*``,
                               ``gain_margin*``, ``gain_margin_lower*``, ``phase_margin*``,
                               ``crossover*``, ``bandwidth``), each a list over the axes
``spec``, ``uncertainty``      the design spec and the uncertainty box (provenance)
``certified``                  true when the certificate holds (:mod:`design.certificate`): no
                               wheel needs more than ``voltage_limit`` on the design scenarios
``certificate``                one line: what is certified, or why not
``bound_used``                 ``"voltage"`` or ``"layer"`` (the same as ``bound_method``)
``bound_reason``               why: ``"given (--bound)"`` or what ``auto`` tried
``rejected``                   ``[[bound, reason], ...]`` the bounds ``auto`` tried and did not use
``authority``                  acceleration the drives give per axis at rest at full voltage,
                               m/s^2, m/s^2, rad/s^2 (least favourable heading)
``demand``                     largest acceleration the law may ask per axis, same units
``voltage_needed``             worst-case ``|u_k|`` per wheel (a list over the wheels), V
``voltage_limit``              the drives' limit, V (a number)
``scenarios``                  the design scenarios (reference and initial pose), names
``start``, ``join_time``       ``"step"`` or ``"shaped"`` (:mod:`design.start`); the join
                               time per scenario (s), null for the step start
``initial_error``              largest ``|e(0)|`` over them, m, m, rad
``steady_residual``            what the PD transient from the initial error still leaves in the
                               last second of a design scenario, m, m, rad (bound over it)
``steady_error_bound``         the proven bound of ``|e|`` over the last second of the design
                               scenarios, every plant of the box (:mod:`design.sampled`), m, rad;
                               ``null`` unless certified (the proof assumes a linear law)
``error_peak_bound``           the proven bound of ``|e(t)|`` over the whole scenarios (the
                               initial error included), m, rad; ``null`` likewise
``surface_bound``              the proven bound of ``|s_k|`` (any ``Phi`` above it keeps the law
                               linear), m/s, rad/s; ``null`` likewise
``surface_known``              its part from the initial error and the held reference on the
                               cells' centre plants, m/s, rad/s; ``null`` likewise
``timing``                     the timing the proof covers (a string; ``null`` likewise)
``plant_cells``                ``[xy, theta]``: cells of plants the proof covers the box with
=============================  ==================================================================

With ``certified`` true, for every plant of the box and every load within its bounds,
on each design scenario from its initial pose: ``|s_k| <= Phi`` at every sample, the
error within ``error_peak_bound`` and, in the last second, ``steady_error_bound``, and
no wheel above ``voltage_needed`` (:mod:`design.sampled`, ``docs/certificate.md``).
"""

from __future__ import annotations

import math
from typing import Any

from design.analysis import LoopReport
from design.tune import Design
from omni_toolbox.controllers import PID

__all__ = ["design_json", "design_table"]

_LOOP_KEYS = (
    "gain_margin",
    "gain_margin_lower",
    "phase_margin_deg",
    "crossover",
    "gain_margin_discrete",
    "gain_margin_lower_discrete",
    "phase_margin_discrete_deg",
    "crossover_discrete",
    "bandwidth",
)


def _number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _poles(poles: tuple[complex, ...]) -> list[list[float]]:
    return [[float(p.real), float(p.imag)] for p in poles]


def _loop(reports: list[LoopReport]) -> dict[str, Any]:
    data: dict[str, Any] = {
        "poles_continuous": [_poles(r.poles_continuous) for r in reports],
        "poles_discrete": [_poles(r.poles_discrete) for r in reports],
        "damping_continuous": [list(r.damping_continuous) for r in reports],
        "damping_discrete": [list(r.damping_discrete) for r in reports],
    }
    for key in _LOOP_KEYS:
        data[key] = [_number(getattr(r, key)) for r in reports]
    return data


def design_json(design: Design) -> dict[str, Any]:
    """The report as a JSON-ready dict; keys in the module docstring."""
    gains = design.gains
    bound = design.perturbation
    data: dict[str, Any] = {"sample_time": gains.sample_time, "axes": ["x", "y", "theta"]}
    for name in ("kp", "kd", "rho", "phi", "kp_pid", "ki_pid", "kd_pid"):
        data[name] = list(gains.column(name))
    data["delta"] = [a.bounds.delta for a in design.axes]
    data["bound_method"] = design.bound_method
    data["delta_voltage"] = list(bound.delta)
    layer = design.layer
    data["delta_layer"] = None if layer is None else list(layer.delta)
    data["delta_corners"] = list(bound.delta_corners)
    data["delta_damping"] = list(bound.damping_part)
    data["delta_input"] = list(bound.input_part)
    data["delta_load"] = list(bound.load_part)
    data.update(_loop([a.pd for a in design.axes]))
    for name in (
        "settling_time",
        "overshoot_percent",
        "settling_time_discrete",
        "overshoot_discrete_percent",
    ):
        data[name] = [getattr(a.transient, name) for a in design.axes]
    for name in ("error_bound", "error_bound_peak", "kappa", "kappa_effective"):
        data[name] = [getattr(a.bounds, name) for a in design.axes]
    data["velocity_envelope"] = list(bound.velocity_envelope)
    data["voltage"] = bound.voltage
    data["input_gain_ratio"] = list(bound.input_gain_ratio)
    data[PID.name] = {
        "kp": data["kp_pid"],
        "ki": data["ki_pid"],
        "kd": data["kd_pid"],
        **_loop([a.pid for a in design.axes]),
    }
    equivalent = [a.gains.equivalent_pid for a in design.axes]
    data["equivalent_pid"] = {
        "kp": [e[0] for e in equivalent],
        "ki": [e[1] for e in equivalent],
        "kd": [e[2] for e in equivalent],
        **_loop([a.equivalent_pid for a in design.axes]),
    }
    data["spec"] = dict(gains.spec)
    data["uncertainty"] = dict(gains.uncertainty)
    data.update(_certificate(design))
    return data


def _certificate(design: Design) -> dict[str, Any]:
    certificate = design.certificate
    proof = design.sampled
    proven = proof if design.certified else None
    return {
        "certified": design.certified,
        "certificate": "" if certificate is None else certificate.reason,
        "bound_used": design.bound_used,
        "bound_reason": design.bound_reason,
        "rejected": [[name, why] for name, why in design.rejected],
        "authority": None if certificate is None else list(certificate.authority),
        "demand": None if certificate is None else list(certificate.demand),
        "voltage_needed": None if certificate is None else list(certificate.voltage_needed),
        "voltage_limit": None if certificate is None else certificate.voltage_limit,
        "scenarios": list(design.scenarios),
        "start": design.start,
        "join_time": list(design.join_times) or None,
        "initial_error": list(design.initial_error),
        "steady_residual": list(design.steady_residual),
        # The proof's bounds hold only where the law stays linear: shown when certified.
        "steady_error_bound": None if proven is None else list(proven.steady_error),
        "error_peak_bound": None if proven is None else list(proven.error_peak),
        "surface_bound": None if proven is None else list(proven.surface),
        "surface_known": None if proven is None else list(proven.surface_known),
        "timing": None if proof is None else proof.timing,
        "plant_cells": None if proof is None else list(proof.cells),
    }


def _fmt(value: Any) -> str:
    if value is None:
        return "inf"
    if isinstance(value, list):
        return " ".join(_fmt_pole(v) for v in value)
    return f"{value:.5g}"


_POLE_NOISE = 1e-4
"""Relative size of an imaginary part printed as zero: a root of multiplicity m moves
by about eps^(1/m) of its size when computed (a triple root: 6e-6), far below this."""


def _fmt_pole(value: Any) -> str:
    if isinstance(value, list):
        re, im = value
        if abs(im) <= _POLE_NOISE * abs(complex(re, im)):
            return f"{re:.4g}"
        return f"{re:.4g}{im:+.4g}j"
    return f"{value:.4g}"


def _fmt_once(values: list[float]) -> str:
    """Each value once, in order: a pole pair or a repeated root shares one damping ratio."""
    return " ".join(dict.fromkeys(f"{v:.4g}" for v in values))


_ROWS = (
    ("PD (eq. (47))", None),
    ("kp [1/s^2]", "kp"),
    ("kd [1/s]", "kd"),
    ("damping, continuous", "damping_continuous"),
    ("settling time 2% [s]", "settling_time"),
    ("overshoot [%]", "overshoot_percent"),
    ("settling time, sampled [s]", "settling_time_discrete"),
    ("overshoot, sampled [%]", "overshoot_discrete_percent"),
    ("gain margin", "gain_margin"),
    ("phase margin [deg]", "phase_margin_deg"),
    ("crossover [rad/s]", "crossover"),
    ("gain margin, sampled", "gain_margin_discrete"),
    ("phase margin, sampled [deg]", "phase_margin_discrete_deg"),
    ("Switching (eqs. (50)-(52))", None),
    ("delta (eq. (51)), used [m/s^2, rad/s^2]", "delta"),
    ("rho [m/s^2, rad/s^2]", "rho"),
    ("Phi [m/s, rad/s]", "phi"),
    ("kappa = T_s rho / Phi", "kappa"),
    ("kappa x max gain ratio", "kappa_effective"),
    ("error bound ||h||_1 Phi [m, rad]", "error_bound"),
    ("Phi / kd [m, rad]", "error_bound_peak"),
    ("PD transient left, last 1 s [m, rad]", "steady_residual"),
    ("proven |e|, last 1 s [m, rad]", "steady_error_bound"),
    ("proven |e|, whole run [m, rad]", "error_peak_bound"),
    ("proven |s_k| [m/s, rad/s]", "surface_bound"),
    ("initial error |e(0)| [m, rad]", "initial_error"),
    ("Authority (at rest, full voltage)", None),
    ("drives give [m/s^2, rad/s^2]", "authority"),
    ("law may ask [m/s^2, rad/s^2]", "demand"),
)

_VOLTAGE_ROWS = (
    ("delta over the voltage range", "delta_voltage"),
    ("  from (A^ - A) P'", "delta_damping"),
    ("  from (B^ - B) U_C", "delta_input"),
    ("  from H F", "delta_load"),
    ("  at box corners", "delta_corners"),
    ("velocity envelope [m/s, rad/s]", "velocity_envelope"),
)

_LAYER_ROWS = (
    ("delta, boundary layer", "delta_layer"),
    ("  |s_k| from e(0), centre plants", "surface_known"),
)


def _rows(data: dict[str, Any]) -> list[tuple[str, list[str] | None]]:
    rows: list[tuple[str, list[str] | None]] = []
    for label, key in _ROWS:
        if key is not None and data[key] is None:
            continue
        fmt = _fmt_once if key == "damping_continuous" else _fmt
        rows.append((label, None if key is None else [fmt(v) for v in data[key]]))
        if key == "delta" and data["bound_used"] == "voltage":
            rows.extend((lab, [_fmt(v) for v in data[k]]) for lab, k in _VOLTAGE_ROWS)
        if key == "delta" and data["bound_used"] == "layer":
            rows.extend(
                (lab, [_fmt(v) for v in data[k]]) for lab, k in _LAYER_ROWS if data[k] is not None
            )
    if data["bound_used"] == "layer":
        # Computed on the reference envelope, not the one a voltage design would use:
        # shown apart, as what the voltage-range analysis gives there, not as a rival.
        rows.append(("Voltage-range analysis on the reference envelope (not used)", None))
        rows.extend((lab, [_fmt(v) for v in data[k]]) for lab, k in _VOLTAGE_ROWS)
    rows.append(("PID (eq. (36)); ISMC in its layer (equivalent PID)", None))
    for group, title in ((PID.name, PID.label), ("equivalent_pid", "equivalent")):
        for key, label in (
            ("kp", "kp"),
            ("ki", "ki"),
            ("kd", "kd"),
            ("gain_margin_discrete", "gain margin, sampled"),
            ("gain_margin_lower_discrete", "gain-reduction margin, sampled"),
            ("phase_margin_discrete_deg", "phase margin, sampled [deg]"),
        ):
            rows.append((f"{title} {label}", [_fmt(v) for v in data[group][key]]))
    return rows


def design_table(design: Design) -> str:
    """A readable table: one row per quantity, one column per axis x, y, theta."""
    data = design_json(design)
    rows = _rows(data)
    label_width = max(len(label) for label, cells in rows if cells is not None)
    width = max(len(cell) for _, cells in rows if cells is not None for cell in cells)
    header = f"{'':<{label_width}}  " + "  ".join(f"{a:>{width}}" for a in ("x", "y", "theta"))
    volts = ", ".join(f"{v:.3g}" for v in data["voltage_needed"] or [])
    lines = [
        data["certificate"] or "certificate: not computed",
        f"T_s = {data['sample_time']:g} s; spec {data['spec'].get('method')}; "
        f"delta by the {data['bound_used']} bound ({data['bound_reason']}); "
        f"design scenarios {', '.join(data['scenarios'])}"
        + (
            ""
            if data["join_time"] is None
            else " with the shaped start (joined by "
            + ", ".join(f"{t:.3g}" for t in data["join_time"])
            + " s)"
        ),
        f"voltage needed per wheel {volts} V of {data['voltage_limit']:g} V",
        f"timing: {data['timing'] or 'no sampled-data proof'}; plant cells "
        f"{'x'.join(str(c) for c in data['plant_cells'] or [])} (xy x theta)",
    ]
    lines.extend(f"not used: {name} bound: {why}" for name, why in data["rejected"])
    for label, cells in rows:
        if cells is None:
            lines.extend(["", label, header])
        else:
            lines.append(f"{label:<{label_width}}  " + "  ".join(f"{c:>{width}}" for c in cells))
    lines.extend(["", "Closed-loop poles: continuous (s) | sampled with the delay (z)"])
    loops = (("PD", data), (PID.label, data[PID.name]), ("equivalent", data["equivalent_pid"]))
    for title, block in loops:
        for index, axis in enumerate(data["axes"]):
            continuous = _fmt(block["poles_continuous"][index])
            discrete = _fmt(block["poles_discrete"][index])
            lines.append(f"  {title} {axis:<5}  {continuous} | {discrete}")
    return "\n".join(lines)
