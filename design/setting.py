"""The checked options of :func:`design.tune.tune` as one :class:`~design.candidate.Setting`.

:func:`build_setting` checks the options (sample time, gains, loops the sample rate must
honour, envelopes no lower than the design scenarios' reference), samples the design
scenarios and attaches the sampled-data proof (:mod:`design.sampled`), cached per
inputs (``--fastest`` proves its result twice), or the one line why it does not apply.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from collections.abc import Sequence

import numpy as np

from design.axes import check_options, per_axis
from design.candidate import Setting
from design.envelope import ScenarioLike, resolve_scenarios, samples_peaks
from design.loop_checks import check_linear_loops, check_pd_gains
from design.sampled import SampledBound, sampled_bound
from design.specs import PDSpec, pd_gains
from design.start import start_scenarios
from design.transient import sample_scenario
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import SpecError
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import Scenario
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = ["DEFAULT_MARGIN", "DEFAULT_SCENARIOS", "build_setting"]

DEFAULT_MARGIN = 0.2
"""``rho = (1 + margin) delta + eta``: 20 % above the bound."""

DEFAULT_SCENARIOS = ("line", "circle")
"""The paper's two scenarios (Section VI), from their initial poses."""


def build_setting(
    robot: RobotParams | None,
    spec: PDSpec | Sequence[PDSpec],
    *,
    uncertainty: UncertaintySpec | None,
    sample_time: float,
    alpha: float,
    kappa: float,
    margin: float,
    eta: float,
    error_bound: tuple[float, float, float] | None,
    velocity_envelope: tuple[float, float, float] | None,
    voltage: float | None,
    bound: str,
    acceleration_envelope: tuple[float, float, float] | None,
    scenarios: ScenarioLike | Sequence[ScenarioLike],
    start: str = "step",
    join_time: float | Sequence[float] | None = None,
) -> tuple[tuple[PDSpec, PDSpec, PDSpec], Setting]:
    """The checked options of :func:`tune` as one :class:`Setting`, with its proof.

    ``start`` and ``join_time`` start the design scenarios (:func:`design.start.start_scenarios`).
    """
    robot = RobotParams.default() if robot is None else robot
    uncertainty = UncertaintySpec.default() if uncertainty is None else uncertainty
    check_options(sample_time, alpha, kappa, margin, eta, error_bound)
    specs = per_axis(spec)
    pd = tuple(_pd_gains(s) for s in specs)
    for axis, (kp, kd) in zip(AXES, pd, strict=True):
        # The linear loops first: a spec the sample rate cannot honour is the likelier fault.
        check_pd_gains(axis, kp, kd, sample_time)
        check_linear_loops(axis, kp, kd, sample_time, alpha)
    if voltage is not None and not (math.isfinite(voltage) and voltage > 0.0):
        raise SpecError(f"voltage must be a finite number > 0 V, got {voltage!r}")
    if bound not in ("auto", "voltage", "layer"):
        raise SpecError(f"bound must be 'auto', 'voltage' or 'layer', got {bound!r}")
    setting = Setting(
        robot=robot,
        uncertainty=uncertainty,
        pd=pd,  # type: ignore[arg-type]
        cases=tuple(
            sample_scenario(case)
            for case in start_scenarios(robot, resolve_scenarios(scenarios), start, join_time)
        ),
        sample_time=sample_time,
        alpha=alpha,
        kappa=kappa,
        margin=margin,
        eta=eta,
        targets=(None, None, None) if error_bound is None else tuple(error_bound),  # type: ignore[arg-type]
        velocity_envelope=velocity_envelope,
        acceleration_envelope=acceleration_envelope,
        voltage=voltage,
    )
    _check_envelopes(setting)
    return specs, dataclasses.replace(setting, sampled=_prove(setting))


def _prove(setting: Setting) -> SampledBound | str:
    """The sampled-data proof (:mod:`design.sampled`), or the one line why it does not apply."""
    scenarios = tuple(case.scenario for case in setting.cases)
    return _proof(
        setting.robot,
        setting.uncertainty,
        setting.pd,
        setting.sample_time,
        setting.kappa,
        scenarios,
    )


@functools.lru_cache(maxsize=8)
def _proof(
    robot: RobotParams,
    uncertainty: UncertaintySpec,
    pd: tuple[tuple[float, float], ...],
    sample_time: float,
    kappa: float,
    scenarios: tuple[Scenario, ...],
) -> SampledBound | str:
    """:func:`_prove` of hashable inputs, cached: ``--fastest`` proves its result twice."""
    try:
        return sampled_bound(
            robot,
            uncertainty,
            pd,
            sample_time=sample_time,
            kappa=kappa,
            cases=[sample_scenario(scenario) for scenario in scenarios],
        )
    except SpecError as error:
        return str(error)


def _check_envelopes(setting: Setting) -> None:
    """Refuse a given envelope below what the design scenarios' own reference reaches."""
    for name, given in (
        ("velocity", setting.velocity_envelope),
        ("acceleration", setting.acceleration_envelope),
    ):
        if given is None:
            continue
        need = samples_peaks(setting.cases, name)
        low = [i for i in range(3) if given[i] < need[i]]
        if low:
            i = low[0]
            # The command line has --velocity-envelope; the acceleration one is the API's.
            option = "--velocity-envelope" if name == "velocity" else "acceleration_envelope"
            raise SpecError(
                f"{option} {','.join(f'{v:g}' for v in given)}: axis {AXES[i]} is "
                f"{given[i]:g}, below the {need[i]:.4g} the design scenarios' reference reaches "
                f"({'+'.join(setting.names)}); give at least that, or leave it out"
            )


def _pd_gains(spec: PDSpec) -> tuple[float, float]:
    """:func:`design.specs.pd_gains`, with numeric failure on extreme specs as a SpecError."""
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            kp, kd = pd_gains(spec)
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
        given = " ".join(
            f"--{key.replace('_percent', '').replace('_deg', '').replace('_', '-')} "
            + (",".join(f"{v:g}" for v in value) if isinstance(value, list) else f"{value:g}")
            for key, value in spec.to_dict().items()
            if key != "method"
        )
        raise SpecError(
            f"the spec {given} gives no usable PD gains ({error}); choose values nearer the "
            "robot's time scale (e.g. --omega-n 10 --zeta 1)"
        ) from None
    return float(kp), float(kd)
