"""The acceptance checks of the sampled loops: what a spec must meet at the sample rate.

Each check raises :class:`~omni_toolbox.exceptions.SpecError` with a one-line
message saying what failed and what would fix it:

* a closed-loop bandwidth above :data:`MAX_BANDWIDTH_FRACTION` of the
  Nyquist frequency ``pi / T_s``;
* an unstable sampled closed loop (PD, PID or boundary layer), sampled with
  one sample of computation delay (:mod:`design.plant`);
* a sampled phase margin below :data:`MIN_PHASE_MARGIN_DEG` or gain margin
  below :data:`MIN_GAIN_MARGIN` (PD, PID, boundary layer); the boundary
  layer's gain margins must also cover the input-gain ratios of the box, so
  that every plant in it keeps the linear layer stable.
"""

from __future__ import annotations

import math

from design.analysis import LoopReport, analyse_loop
from design.pid import pid_gains
from omni_toolbox.exceptions import SpecError

__all__ = [
    "MAX_BANDWIDTH_FRACTION",
    "MIN_DAMPING",
    "MIN_GAIN_MARGIN",
    "MIN_PHASE_MARGIN_DEG",
    "MIN_POLE_RATE",
    "check_layer",
    "check_linear_loops",
    "check_loop",
    "check_pd_gains",
]

MIN_PHASE_MARGIN_DEG = 30.0
"""Floor of every sampled phase margin, deg."""
MIN_GAIN_MARGIN = 2.0
"""Floor of every sampled gain margin, a factor (6 dB)."""
MAX_BANDWIDTH_FRACTION = 0.2
"""Largest closed-loop bandwidth as a fraction of the Nyquist frequency ``pi / T_s``."""
MIN_POLE_RATE = 1e-3
"""Slowest PD closed-loop pole accepted, rad/s (slower: the error would take hours to settle)."""
MIN_DAMPING = 0.05
"""Smallest PD damping ratio ``K_d / (2 sqrt(K_p))`` accepted before the loop analysis."""


def check_pd_gains(axis: str, kp: float, kd: float, sample_time: float) -> None:
    """The PD gains a spec gave are usable: finite, positive, poles in a sane range.

    Checked before the python-control analysis, which misbehaves (warnings,
    overflow) on gains far outside what any sample rate can honour.
    """
    where = f"axis {axis}: the spec gives K_p = {kp:.4g} 1/s^2, K_d = {kd:.4g} 1/s"
    if not (math.isfinite(kp) and math.isfinite(kd) and kp > 0.0 and kd > 0.0):
        raise SpecError(f"{where}; both must be finite and > 0: change the spec")
    fastest = (
        0.5 * (kd + math.sqrt(max(kd * kd - 4.0 * kp, 0.0))) if kd * kd >= 4 * kp else math.sqrt(kp)
    )
    slowest = kp / fastest
    nyquist = math.pi / sample_time
    if fastest > MAX_BANDWIDTH_FRACTION * nyquist:
        raise SpecError(
            f"{where}: a closed-loop pole at {fastest:.4g} rad/s is above "
            f"{MAX_BANDWIDTH_FRACTION:g} of the Nyquist frequency {nyquist:.4g} rad/s at "
            f"T_s = {sample_time:g} s; lower the bandwidth or raise the sample rate"
        )
    if slowest < MIN_POLE_RATE:
        raise SpecError(
            f"{where}: a closed-loop pole at {slowest:.4g} rad/s is slower than "
            f"{MIN_POLE_RATE:g} rad/s; raise the bandwidth"
        )
    if kd / (2.0 * math.sqrt(kp)) < MIN_DAMPING:
        raise SpecError(
            f"{where}: damping ratio {kd / (2.0 * math.sqrt(kp)):.3g} is below {MIN_DAMPING:g}; "
            "raise the damping"
        )


def check_loop(name: str, axis: str, report: LoopReport, sample_time: float) -> None:
    where = f"axis {axis}: {name} at T_s = {sample_time:g} s"
    if report.spectral_radius >= 1.0:
        raise SpecError(
            f"{where}: the sampled closed loop with one sample of delay is unstable "
            f"(|z| = {report.spectral_radius:.4g}); lower the bandwidth or raise the sample rate"
        )
    if report.phase_margin_discrete_deg < MIN_PHASE_MARGIN_DEG:
        # Say whether sampling is the cause or the continuous loop itself is too lightly damped.
        remedy = (
            "raise the damping (the continuous loop is below the floor already)"
            if report.phase_margin_deg < MIN_PHASE_MARGIN_DEG
            else "lower the bandwidth or raise the sample rate"
        )
        raise SpecError(
            f"{where}: sampled phase margin {report.phase_margin_discrete_deg:.3g} deg "
            f"(continuous {report.phase_margin_deg:.3g} deg) is below the floor "
            f"{MIN_PHASE_MARGIN_DEG:g} deg; {remedy}"
        )
    if report.gain_margin_discrete < MIN_GAIN_MARGIN:
        raise SpecError(
            f"{where}: sampled gain margin {report.gain_margin_discrete:.3g} is below the floor "
            f"{MIN_GAIN_MARGIN:g}; lower the bandwidth or raise the sample rate"
        )
    if report.gain_margin_lower_discrete > 1.0 / MIN_GAIN_MARGIN:
        raise SpecError(
            f"{where}: sampled gain-reduction margin {report.gain_margin_lower_discrete:.3g} is "
            f"above {1.0 / MIN_GAIN_MARGIN:g} (the loop goes unstable at half its gain); "
            "lower the integral gain"
        )


def check_linear_loops(
    axis: str, kp: float, kd: float, sample_time: float, alpha: float
) -> tuple[LoopReport, LoopReport]:
    """Analyse and check the PD and the comparison PID loops; cached, so cheap to repeat."""
    pd_report = analyse_loop(kp, kd, 0.0, sample_time)
    _check_bandwidth(axis, pd_report, sample_time)
    check_loop("PD", axis, pd_report, sample_time)
    kp_pid, ki_pid, kd_pid = pid_gains(kp, kd, alpha=alpha)
    pid_report = analyse_loop(kp_pid, kd_pid, ki_pid, sample_time)
    check_loop("PID", axis, pid_report, sample_time)
    return pd_report, pid_report


def check_layer(
    axis: str, layer: LoopReport, sample_time: float, ratios: tuple[float, float]
) -> None:
    check_loop("ISMC boundary layer (equivalent PID)", axis, layer, sample_time)
    low_ratio, ratio = ratios
    if not layer.gain_margin_lower_discrete < low_ratio <= ratio < layer.gain_margin_discrete:
        raise SpecError(
            f"axis {axis}: the boundary layer's sampled gain margins "
            f"[{layer.gain_margin_lower_discrete:.3g}, {layer.gain_margin_discrete:.3g}] do not "
            f"cover the input-gain ratios [{low_ratio:.3g}, {ratio:.3g}] of the uncertainty box; "
            "use a smaller kappa, less uncertainty or a higher sample rate"
        )


def _check_bandwidth(axis: str, report: LoopReport, sample_time: float) -> None:
    nyquist = math.pi / sample_time
    if report.bandwidth > MAX_BANDWIDTH_FRACTION * nyquist:
        raise SpecError(
            f"axis {axis}: closed-loop bandwidth {report.bandwidth:.4g} rad/s is above "
            f"{MAX_BANDWIDTH_FRACTION:g} of the Nyquist frequency {nyquist:.4g} rad/s at "
            f"T_s = {sample_time:g} s; lower the bandwidth or raise the sample rate"
        )
