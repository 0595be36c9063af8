"""One axis designed: PD and PID gains checked, ``rho`` and ``Phi`` from ``delta``, the loops.

:func:`design_axis` runs steps 1, 2 and 4 of :mod:`design.tune` for one axis
once ``delta`` (step 3) is known; :func:`check_options` validates the options
of :func:`design.tune.tune`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from design.analysis import analyse_loop, error_transient
from design.bounds import switching_bounds
from design.loop_checks import check_layer, check_linear_loops
from design.pid import pid_gains
from design.record import AxisDesign
from design.specs import PDSpec
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import SpecError
from omni_toolbox.gains import AxisGains

__all__ = ["check_options", "design_axis", "per_axis"]

_UNITS = ("m", "m", "rad")


def per_axis(spec: PDSpec | Sequence[PDSpec]) -> tuple[PDSpec, PDSpec, PDSpec]:
    if isinstance(spec, Sequence):
        if len(spec) != 3:
            raise SpecError(f"spec must be one spec or 3 (x, y, theta), got {len(spec)}")
        return (spec[0], spec[1], spec[2])
    return (spec, spec, spec)


def check_options(
    sample_time: float,
    alpha: float,
    kappa: float,
    margin: float,
    eta: float,
    error_bound: tuple[float, float, float] | None,
) -> None:
    checks = [
        ("sample_time", sample_time, sample_time > 0.0, "> 0 s"),
        ("alpha", alpha, alpha > 0.0, "> 0"),
        ("kappa", kappa, 0.0 < kappa < 1.0, "in (0, 1)"),
        ("margin", margin, margin >= 0.0, ">= 0"),
        ("eta", eta, eta >= 0.0, ">= 0"),
    ]
    for name, value, ok, expected in checks:
        if not (math.isfinite(value) and ok):
            raise SpecError(f"{name} must be a finite number {expected}, got {value!r}")
    if error_bound is not None and (
        len(error_bound) != 3 or not all(math.isfinite(b) and b > 0.0 for b in error_bound)
    ):
        raise SpecError(
            f"error_bound must be 3 finite numbers > 0 (m, m, rad), got {error_bound!r}"
        )


def design_axis(
    index: int,
    pd: tuple[float, float],
    delta: float,
    gain_ratios: tuple[float, float],
    *,
    sample_time: float,
    alpha: float,
    kappa: float,
    margin: float,
    eta: float,
    target: float | None,
) -> AxisDesign:
    axis = AXES[index]
    kp, kd = pd
    pd_report, pid_report = check_linear_loops(axis, kp, kd, sample_time, alpha)
    kp_pid, ki_pid, kd_pid = pid_gains(kp, kd, alpha=alpha)
    bounds = switching_bounds(
        delta,
        axis=axis,
        unit=_UNITS[index],
        kp=kp,
        kd=kd,
        sample_time=sample_time,
        kappa=kappa,
        margin=margin,
        eta=eta,
        gain_ratio=gain_ratios[1],
        target_error=target,
    )
    gains = AxisGains(
        kp=kp,
        kd=kd,
        rho=bounds.rho,
        phi=bounds.phi,
        kp_pid=kp_pid,
        ki_pid=ki_pid,
        kd_pid=kd_pid,
    )
    if gains.rho == 0.0:
        # No uncertainty, no switching: the ISMC is the PD of eq. (47) (Phi = 0 is unused).
        layer = pd_report
    else:
        # 12 significant digits: rho/Phi = kappa/T_s up to round-off on every axis and for
        # every bound tried, so the cached analysis is shared instead of repeated.
        eq_kp, eq_ki, eq_kd = (float(f"{g:.12g}") for g in gains.equivalent_pid)
        layer = analyse_loop(eq_kp, eq_kd, eq_ki, sample_time)
        check_layer(axis, layer, sample_time, gain_ratios)
    return AxisDesign(
        axis=axis,
        gains=gains,
        pd=pd_report,
        pid=pid_report,
        equivalent_pid=layer,
        transient=error_transient(kp, kd, sample_time),
        bounds=bounds,
    )
