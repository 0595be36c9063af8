"""Velocity and acceleration envelopes that the perturbation bound ``delta`` covers.

Velocity envelope
-----------------
With ``bound="layer"`` only the reference envelope enters (the error
velocity is inside the loop). With ``bound="voltage"``, ``delta`` depends
on the robot's velocity ``P_w' = P_des' - e'``. By default the envelope
is, per axis, the largest ``|P_des' - e_0'|`` over the design scenarios (the
reference speed with the initial error's transient ``e_0`` of
:mod:`design.transient`; the paper's line and circle, Section VI, by default)
plus the error velocity that ``|s| <= Phi`` permits
(:func:`design.bounds.error_gains`). ``Phi`` grows with ``delta``, so the two
are solved as a fixed point. It contracts when the layer is thin enough;
for the default robot at 1 kHz the theta allowance (14.5 rad/s) dwarfs the
reference (0 rad/s), because the yaw damping is the most uncertain term, and
below about 750 Hz it diverges (a SpecError). ``bound="layer"`` has no such
loop. A given ``velocity_envelope`` is used as it is.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from design.bounds import error_gains
from design.perturbation import PerturbationBound, perturbation_bound
from design.transient import ScenarioSamples
from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import SpecError
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import SCENARIOS, Scenario, scenario
from omni_toolbox.uncertainty import UncertaintySpec

__all__ = [
    "EnvelopeDivergesError",
    "reference_acceleration_envelope",
    "reference_velocity_envelope",
    "resolve_scenarios",
    "samples_peaks",
    "transient_velocity_envelope",
    "velocity_fixed_point",
]

ScenarioLike = Scenario | str


def resolve_scenarios(scenarios: ScenarioLike | Sequence[ScenarioLike]) -> tuple[Scenario, ...]:
    """Scenarios by name (``omni_toolbox.scenarios``) or as given; at least one.

    Any :class:`~omni_toolbox.trajectories.Trajectory` becomes a design scenario as
    ``Scenario(name, trajectory, initial_pose, duration)``.
    """
    items = [scenarios] if isinstance(scenarios, Scenario | str) else list(scenarios)
    if not items:
        raise SpecError("scenarios must name at least one design scenario, got none")
    resolved = []
    for item in items:
        if isinstance(item, str):
            resolved.append(scenario(item))
        elif isinstance(item, Scenario):
            resolved.append(item)
        else:
            raise SpecError(
                f"scenarios must be scenario names or Scenario objects, got {item!r} of type "
                f"{type(item).__name__}"
            )
    return tuple(resolved)


def samples_peaks(cases: Sequence[ScenarioSamples], which: str) -> tuple[float, float, float]:
    """Largest ``|P_des'|`` (``which="velocity"``) or ``|P_des''|`` per axis over ``cases``."""
    peaks = np.max([np.max(np.abs(getattr(c.reference, which)), axis=0) for c in cases], axis=0)
    return (float(peaks[0]), float(peaks[1]), float(peaks[2]))


def transient_velocity_envelope(
    cases: Sequence[ScenarioSamples], pd: Sequence[tuple[float, float]]
) -> tuple[float, float, float]:
    """Largest ``|P_des'(t) - e_0'(t)|`` per axis over ``cases`` (module docstring), m/s, rad/s."""
    kp = np.array([g[0] for g in pd])
    kd = np.array([g[1] for g in pd])
    peaks = np.zeros(3)
    for case in cases:
        _, rate = case.free(kp, kd)
        peaks = np.maximum(peaks, np.max(np.abs(case.reference.velocity - rate), axis=0))
    return (float(peaks[0]), float(peaks[1]), float(peaks[2]))


def reference_velocity_envelope(
    scenarios: Sequence[str] = ("line", "circle"), *, samples: int = 4001
) -> tuple[float, float, float]:
    """Largest ``|P_des'|`` per axis over the named scenarios (``omni_toolbox.scenarios``)."""
    return _reference_peaks(scenarios, samples, "velocity")


def reference_acceleration_envelope(
    scenarios: Sequence[str] = ("line", "circle"), *, samples: int = 4001
) -> tuple[float, float, float]:
    """Largest ``|P_des''|`` per axis over the named scenarios."""
    return _reference_peaks(scenarios, samples, "acceleration")


def _reference_peaks(
    scenarios: Sequence[str], samples: int, which: str
) -> tuple[float, float, float]:
    peaks = np.zeros(3)
    for name in scenarios:
        case = SCENARIOS[name]
        times = np.linspace(0.0, case.duration, samples)
        values = getattr(case.trajectory.evaluate(times), which)
        peaks = np.maximum(peaks, np.max(np.abs(values), axis=0))
    return (float(peaks[0]), float(peaks[1]), float(peaks[2]))


class EnvelopeDivergesError(SpecError):
    """The voltage bound's velocity fixed point does not converge (module docstring)."""


def velocity_fixed_point(
    robot: RobotParams,
    uncertainty: UncertaintySpec,
    pd: Sequence[tuple[float, float]],
    *,
    reference: tuple[float, float, float],
    voltage: float | None,
    layer_time: float,
    margin: float,
    eta: float,
) -> PerturbationBound:
    """Fixed point of envelope = reference + (error velocity allowed by Phi); module docstring."""
    rate_gains = np.array([error_gains(kp, kd)[1] for kp, kd in pd])
    allowance = growth = np.zeros(3)
    for _ in range(100):
        total = np.asarray(reference) + allowance
        envelope = (float(total[0]), float(total[1]), float(total[2]))
        bound = perturbation_bound(
            robot,
            uncertainty,
            velocity_envelope=envelope,
            voltage=voltage,
        )
        phi = layer_time * ((1.0 + margin) * np.asarray(bound.delta) + eta)  # T_s rho / kappa
        new = rate_gains * phi
        if np.allclose(new, allowance, rtol=1e-9, atol=1e-12):
            return bound
        growth, allowance = new - allowance, new
    growing = ", ".join(AXES[i] for i in np.flatnonzero(growth > 1e-9 * (1.0 + allowance)))
    raise EnvelopeDivergesError(
        f"axis {growing or 'theta'}: the velocity envelope diverges (the error velocity that Phi "
        "permits raises delta, which raises Phi); raise the sample rate, reduce the uncertainty "
        "or give the envelope explicitly (--velocity-envelope X,Y,THETA)"
    )
