"""The certificate checked against the simulator: an oracle written on the public API only.

:func:`violations` tunes with :func:`design.tune.tune` and, when the design is
certified, runs the project's own simulator (:func:`omni_toolbox.simulate.simulate_batch`,
ideal sensing, no voltage saturation) on every corner of the uncertainty box
(``UncertaintySpec.corners``; the nominal robot alone for an exact box), with
every worst-sign constant load within the box's load bounds, on each design
scenario from its initial pose. It returns, per axis, ``max |s| / Phi`` over all
samples (``s`` as the controller computes it, ``BatchResults.s``) and the largest
tracking error of the last second over ``Design.steady_error_bound``, and the
largest voltage of each wheel over the certificate's need for it; where the design
carries its sampled-data proof (``Design.sampled``), also ``max |s|`` over the proven
bound of ``|s_k|`` (which ``Phi`` exceeds by the margin) and ``max |e|`` over the proven
peak error. A sound certificate keeps every ratio at most 1. The slow set also runs
loads that reverse during the run (:func:`reversing_loads`): the certificate covers
any load within the bounds, not only constant ones. The slow tables add four seeded
plants from inside the box to the corners.

The rows of issue 21 (certificates the simulator broke) and a seeded table of
randomised robots, boxes, sample rates and loads are the cases. The simulator is
independent of the design code; nothing here reads ``design`` internals.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from design.specs import PoleSpec
from design.tune import DEFAULT_SCENARIOS, tune
from omni_toolbox import model
from omni_toolbox.disturbances import ConstantLoad, Disturbance, StepLoad
from omni_toolbox.exceptions import SpecError
from omni_toolbox.params import RobotParams, stack_params
from omni_toolbox.scenarios import SCENARIOS, Scenario
from omni_toolbox.simulate import simulate_batch
from omni_toolbox.uncertainty import RELATIVE_PARAMETERS, UncertaintySpec

__all__ = [
    "LIFTED_VOLTAGE",
    "Peaks",
    "Violations",
    "corner_plants",
    "simulate_design",
    "substeps_for",
    "violations",
    "worst_sign_loads",
]

Array = npt.NDArray[np.float64]

LIFTED_VOLTAGE = 1e6
"""V: the drives' limit in the simulations, so that no wheel is clipped (saturation is
checked against the certificate's need instead)."""

STEADY_WINDOW = 1.0
"""s: the steady error is the largest ``|e|`` over the last second of each scenario."""

_LOG_SAMPLES = 1e6
"""Largest ``runs x samples`` simulated in one batch: at 9 + n logged values per sample
(pose, s, U and the n wheel voltages) the log of a batch stays near 100 MB."""

_STEP_RATE = 0.03
"""Largest ``a h`` wanted of the simulator's RK4 steps: ``a`` the plant's fastest velocity
pole (the largest eigenvalue of ``A_w``, eq. (9)), ``h = T_s / substeps``. The certificate
proves bounds of the continuous plant under ZOH, and on an exact box some are attained
(``max |s_theta|``, the voltage need), so the simulator must integrate that plant to well
below :data:`_SLACK`. Measured on the exact-box rows, the RK4 excess over the attained
bound goes as ``(a h)^4``: 2e-4 at ``a h = 0.22`` (gear 50 at 1 kHz), 1.2e-5 at 0.088
(default robot at 200 Hz), 4e-8 at 0.022; at 0.03, about 1e-7."""

_MAX_SUBSTEPS = 32
"""The RK4 steps are unrolled in the compiled loop (32: 5 s to compile once); powers of
two keep the compiled variants few. At 32, gear 50 at 200 Hz (``a T_s = 1.12``) runs at
``a h = 0.035``."""

_SLACK = 1e-6
"""Relative tolerance of the comparisons: the RK4 error left at :data:`_STEP_RATE` and the
rounding of the compiled loop (together up to 9e-8 over the attained bounds of the
exact-box rows)."""

EXACT = UncertaintySpec(
    mass=0.0,
    inertia=0.0,
    torque_constant=0.0,
    armature_resistance=0.0,
    wheel_radius=0.0,
    force=0.0,
    torque=0.0,
)
"""Every parameter exact, no load."""


def _tiny(relative: float, force: float = 0.0, torque: float = 0.0) -> UncertaintySpec:
    """Every relative parameter within ``+-relative``, loads within ``force``, ``torque``."""
    return UncertaintySpec(
        mass=relative,
        inertia=relative,
        torque_constant=relative,
        armature_resistance=relative,
        wheel_radius=relative,
        force=force,
        torque=torque,
    )


_NAN3 = (math.nan, math.nan, math.nan)


@dataclass(frozen=True, slots=True)
class Peaks:
    """The largest values one design reaches in the simulator (:func:`simulate_design`)."""

    s: Array
    """Per axis, ``max |s_k|`` over every sample, plant, load and scenario."""
    error: Array
    """Per axis, ``max |e_k|`` over every sample (the initial error included)."""
    steady_error: Array
    """Per axis, ``max |e_k|`` over the last :data:`STEADY_WINDOW` of each scenario."""
    voltage: Array
    """Per wheel, ``max |u_k|``, V."""
    runs: int
    """Closed loops simulated."""


@dataclass(frozen=True, slots=True)
class Violations:
    """How far the simulator goes beyond what a design's certificate claims.

    Every ratio is a simulated peak over the bound the design states for it, per axis
    (NaN where that bound is 0 or the design does not state it); a sound certificate
    keeps each at most 1.

    Attributes
    ----------
    certified : bool
        Whether :func:`design.tune.tune` certified the design (else nothing was simulated).
    reason : str
        The certificate's one line, or the refusal.
    s_ratio : tuple of 3 float
        ``max |s| / Phi`` over every sample, plant, load and scenario.
    error_ratio : tuple of 3 float
        The largest ``|e|`` of the last second over ``Design.steady_error_bound``.
    surface_ratio : tuple of 3 float
        ``max |s|`` over the proven bound of ``|s_k|`` (``Design.sampled.surface``), when
        the design carries that proof: ``Phi`` is that bound with a margin, and the margin
        must not be what holds ``|s|``.
    peak_error_ratio : tuple of 3 float
        ``max |e|`` over the whole run over the proven ``Design.sampled.error_peak``.
    max_voltage : float
        The largest ``|u_k|`` of any wheel, V (drives not clipped).
    voltage_need : float
        The certificate's largest per-wheel need, V.
    wheel_ratio : float
        The largest, over the wheels, of the simulated ``max |u_k|`` over that wheel's need.
    runs : int
        Closed loops simulated.
    """

    certified: bool
    reason: str
    s_ratio: tuple[float, float, float] = _NAN3
    error_ratio: tuple[float, float, float] = _NAN3
    surface_ratio: tuple[float, float, float] = _NAN3
    peak_error_ratio: tuple[float, float, float] = _NAN3
    max_voltage: float = math.nan
    voltage_need: float = math.nan
    wheel_ratio: float = math.nan
    runs: int = 0

    @property
    def worst(self) -> float:
        """The largest of the axis ratios and ``wheel_ratio``; 0 if none is known."""
        every = (
            *self.s_ratio,
            *self.error_ratio,
            *self.surface_ratio,
            *self.peak_error_ratio,
            self.wheel_ratio,
        )
        return max((v for v in every if not math.isnan(v)), default=0.0)

    def summary(self) -> str:
        """One line with every figure (for assertion messages and the report)."""
        if not self.certified:
            return f"not certified: {self.reason}"

        def three(values: tuple[float, float, float]) -> str:
            return ", ".join(f"{v:.4g}" for v in values)

        return (
            f"max|s|/Phi (x, y, theta) = {three(self.s_ratio)}; steady error / bound = "
            f"{three(self.error_ratio)}; max|s| / proven |s_k| bound = "
            f"{three(self.surface_ratio)}; max|e| / proven peak = "
            f"{three(self.peak_error_ratio)}; max wheel {self.max_voltage:.4g} V of the "
            f"claimed {self.voltage_need:.4g} V (worst wheel at {self.wheel_ratio:.4g} of its "
            f"need; {self.runs} runs)"
        )


def corner_plants(
    robot: RobotParams, box: UncertaintySpec, interior: int = 0, seed: int = 0
) -> list[RobotParams]:
    """Every corner of ``box`` around ``robot`` (the nominal robot alone for an exact box).

    ``interior`` > 0 adds that many plants drawn uniformly inside the box (seeded by
    ``seed``; none for an exact box): the certificate claims every plant of the box,
    and the corners need not be the worst.
    """
    plants = box.corners(robot)
    active = [n for n in RELATIVE_PARAMETERS if getattr(box, n) > 0.0]
    if interior > 0 and active:
        rng = np.random.default_rng(seed)
        plants += [
            box.perturb(robot, {n: float(rng.uniform(-1.0, 1.0)) for n in active})
            for _ in range(interior)
        ]
    return plants


def worst_sign_loads(box: UncertaintySpec) -> list[ConstantLoad]:
    """Constant world-frame loads at the box's bounds, every sign (16, or fewer if one is 0).

    The planar bound is on the length ``|[F_x, F_y]| <= force``: the force points along
    +-x, +-y and the four diagonals (length ``force``), each with the moment ``+-torque``.
    """
    force, torque = box.force, box.torque
    diagonal = force / math.sqrt(2.0)
    planar = [(force, 0.0), (-force, 0.0), (0.0, force), (0.0, -force)]
    planar += [(sx * diagonal, sy * diagonal) for sx, sy in itertools.product((1, -1), repeat=2)]
    loads: dict[tuple[float, float, float], ConstantLoad] = {}
    for (fx, fy), sign in itertools.product(planar, (1.0, -1.0)):
        key = (fx + 0.0, fy + 0.0, sign * torque + 0.0)
        loads.setdefault(key, ConstantLoad(fx=key[0], fy=key[1], m=key[2]))
    return list(loads.values())


def substeps_for(plants: Sequence[RobotParams], sample_time: float) -> int:
    """RK4 steps per sample, a power of two, for ``a h <= _STEP_RATE`` on every plant.

    At most :data:`_MAX_SUBSTEPS`. ``A_w = R A_b R^T`` (eq. (9)) has the eigenvalues of
    ``A_b``, whatever the heading.
    """
    fastest = max(
        float(np.max(np.abs(np.linalg.eigvals(model.dynamics_matrices(p, 0.0)[0])))) for p in plants
    )
    wanted = max(1, math.ceil(fastest * sample_time / _STEP_RATE))
    return min(_MAX_SUBSTEPS, 1 << (wanted - 1).bit_length())


def reversing_loads(box: UncertaintySpec, times: Sequence[float]) -> list[list[Disturbance]]:
    """Each :func:`worst_sign_loads` load, reversed at each of ``times`` (s).

    ``L`` until ``t``, ``-L`` from then on (a constant ``L`` and a step of ``-2 L``):
    within the bounds at every instant. The certificate covers any load within them,
    and a reversal drives the loop harder than a constant.
    """
    return [
        [load, StepLoad(t=t, fx=-2.0 * load.fx, fy=-2.0 * load.fy, m=-2.0 * load.m)]
        for load in worst_sign_loads(box)
        if (load.fx, load.fy, load.m) != (0.0, 0.0, 0.0)
        for t in times
    ]


def _scenario(case: str | Scenario) -> Scenario:
    return SCENARIOS[case] if isinstance(case, str) else case


def simulate_design(
    design: Any,
    robot: RobotParams,
    box: UncertaintySpec,
    loads: Sequence[Disturbance | Sequence[Disturbance]] | None = None,
    scenarios: Sequence[str | Scenario] = DEFAULT_SCENARIOS,
    *,
    lift_voltage: bool = True,
    interior: int = 0,
) -> Peaks:
    """Peaks of a design in the simulator, certified or not (module docstring).

    Parameters
    ----------
    design : Design
        What :func:`design.tune.tune` returned.
    robot : RobotParams
        The nominal robot (the controller's).
    box : UncertaintySpec
        Its corners are the plants; its load bounds give the loads when ``loads`` is None.
    loads : sequence of Disturbance or of sequences of them, optional
        The loads of the runs (each with every plant): one disturbance or the list of one
        run's. Default :func:`worst_sign_loads` of ``box``.
    scenarios : sequence of str or Scenario
        Each from its initial pose, for its duration.
    lift_voltage : bool
        Simulate controller and plants with a limit of :data:`LIFTED_VOLTAGE` (no clipping).
    interior : int
        Plants drawn inside the box besides its corners (:func:`corner_plants`).

    Returns
    -------
    Peaks
        Largest ``|s|``, ``|e|`` (whole run and last :data:`STEADY_WINDOW`) per axis and
        ``|u_k|`` per wheel.
    """
    given = worst_sign_loads(box) if loads is None else list(loads)
    runs_loads = [list(item) if isinstance(item, Sequence) else [item] for item in given]
    nominal, plants = robot, corner_plants(robot, box, interior)
    if lift_voltage:
        nominal = dataclasses.replace(robot, voltage_limit=LIFTED_VOLTAGE)
        plants = [dataclasses.replace(p, voltage_limit=LIFTED_VOLTAGE) for p in plants]
    pairs = list(itertools.product(plants, runs_loads))
    s_peak = np.zeros(3)
    error_peak = np.zeros(3)
    steady_peak = np.zeros(3)
    voltage_peak = np.zeros(len(robot.wheel_angles))
    sample_time = design.gains.sample_time
    substeps = substeps_for(plants, sample_time)
    for case in map(_scenario, scenarios):
        samples = round(case.duration / sample_time) + 1
        chunk = max(1, int(_LOG_SAMPLES // samples))
        for start in range(0, len(pairs), chunk):
            part = pairs[start : start + chunk]
            runs = simulate_batch(
                "ismc",
                case.trajectory,
                case.initial_pose,
                robot=nominal,
                plant_robot=stack_params([p for p, _ in part]),
                gains=design.gains,
                disturbances=[load for _, load in part],
                duration=case.duration,
                substeps=substeps,
            )
            s_peak = np.maximum(s_peak, np.max(np.abs(runs.s), axis=(0, 1)))
            error_peak = np.maximum(error_peak, np.max(np.abs(runs.error), axis=(0, 1)))
            steady = runs.t >= runs.t[-1] - STEADY_WINDOW - 1e-9 * sample_time
            steady_error = np.max(np.abs(runs.error[:, steady]), axis=(0, 1))
            steady_peak = np.maximum(steady_peak, steady_error)
            voltage_peak = np.maximum(voltage_peak, np.max(np.abs(runs.voltage), axis=(0, 1)))
    return Peaks(s_peak, error_peak, steady_peak, voltage_peak, len(pairs) * len(scenarios))


def _ratio(value: Array, bound: Any) -> tuple[float, float, float]:
    """``value / bound`` per axis; NaN where the bound is 0 or not given (None)."""
    if bound is None:
        return _NAN3
    limits = np.asarray(bound, dtype=float)
    out = [float(v / b) if b > 0.0 else math.nan for v, b in zip(value, limits, strict=True)]
    return (out[0], out[1], out[2])


def violations(
    robot: RobotParams,
    box: UncertaintySpec,
    loads: Sequence[Disturbance | Sequence[Disturbance]] | None,
    tune_kwargs: Mapping[str, Any],
    scenarios: Sequence[str | Scenario] = DEFAULT_SCENARIOS,
    *,
    interior: int = 0,
) -> Violations:
    """Tune ``robot`` for ``box`` on ``scenarios`` and measure what the simulator does.

    Parameters
    ----------
    robot : RobotParams
        The nominal robot.
    box : UncertaintySpec
        The uncertainty box given to ``tune`` and whose corners are simulated.
    loads : sequence of Disturbance or of sequences of them, or None
        The loads simulated (:func:`simulate_design`); None: :func:`worst_sign_loads`
        of ``box``.
    tune_kwargs : mapping
        Further keyword arguments of :func:`design.tune.tune` (``spec``,
        ``sample_time``, ...).
    scenarios : sequence of str or Scenario
        The design scenarios, given to ``tune`` and simulated.
    interior : int
        Plants drawn inside the box besides its corners (:func:`corner_plants`).

    Returns
    -------
    Violations
        ``certified=False`` (nothing simulated) when ``tune`` refuses or does not certify.
    """
    try:
        design = tune(robot, uncertainty=box, scenarios=list(scenarios), **tune_kwargs)
    except SpecError as error:
        return Violations(False, str(error))
    certificate = design.certificate
    assert certificate is not None  # tune always attaches one
    if not certificate.certified:
        return Violations(False, certificate.reason)
    peaks = simulate_design(design, robot, box, loads, scenarios, interior=interior)
    # The proof behind the certificate, where the design carries one (Design.sampled).
    proof = getattr(design, "sampled", None)
    need = np.asarray(certificate.voltage_needed, dtype=float)
    return Violations(
        True,
        certificate.reason,
        s_ratio=_ratio(peaks.s, design.gains.column("phi")),
        error_ratio=_ratio(peaks.steady_error, design.steady_error_bound),
        surface_ratio=_ratio(peaks.s, getattr(proof, "surface", None)),
        peak_error_ratio=_ratio(peaks.error, getattr(proof, "error_peak", None)),
        max_voltage=float(np.max(peaks.voltage)),
        voltage_need=float(np.max(need)),
        wheel_ratio=float(np.max(peaks.voltage / need)),
        runs=peaks.runs,
    )


def assert_sound(result: Violations) -> None:
    """Not certified, or certified and every claim the simulator can check holds."""
    if not result.certified:
        return
    assert result.worst <= 1.0 + _SLACK, result.summary()


# ---------------------------------------------------------------------------------------
# The oracle itself.


def test_the_loads_are_at_the_bounds_with_every_sign() -> None:
    box = _tiny(0.0, force=2.0, torque=0.2)
    loads = worst_sign_loads(box)
    assert len(loads) == 16
    forces = np.array([[load.fx, load.fy, load.m] for load in loads])
    np.testing.assert_allclose(np.hypot(forces[:, 0], forces[:, 1]), 2.0)
    np.testing.assert_allclose(np.abs(forces[:, 2]), 0.2)
    assert len({tuple(row) for row in forces.round(12)}) == 16
    assert [(load.fx, load.fy, load.m) for load in worst_sign_loads(EXACT)] == [(0.0, 0.0, 0.0)]
    assert len(worst_sign_loads(_tiny(0.0, torque=0.1))) == 2


def test_an_exact_box_has_the_nominal_robot_as_its_only_corner() -> None:
    robot = RobotParams.default()
    assert corner_plants(robot, EXACT) == [robot]
    assert len(corner_plants(robot, _tiny(0.01))) == 32
    assert corner_plants(robot, EXACT, interior=4) == [robot]
    inside = corner_plants(robot, _tiny(0.01), interior=4)[32:]
    assert len(inside) == 4
    for plant in inside:
        for name in RELATIVE_PARAMETERS:
            ratio = getattr(plant, name) / getattr(robot, name)
            assert 0.99 <= ratio <= 1.01
        assert plant.back_emf_constant == pytest.approx(plant.torque_constant)


def test_the_plant_is_integrated_finely_enough() -> None:
    """Fastest pole 17.5 1/s (default) and 223 1/s (gear 50): a h <= 0.03, up to 32 steps."""
    default = RobotParams.default()
    geared = dataclasses.replace(default, gear_ratio=50.0)
    assert substeps_for([default], 1e-3) == 1
    assert substeps_for([default], 1 / 200) == 4  # 0.0875 / 0.03 = 2.9
    assert substeps_for([default, geared], 1e-3) == 8  # 0.223 / 0.03 = 7.4
    assert substeps_for([geared], 1 / 200) == 32  # 1.12 / 0.03 = 37, capped


def test_the_oracle_sees_a_certificate_that_is_too_small() -> None:
    """Phi and rho shrunk 1000-fold on a default design: the ratio must exceed 1."""
    robot = RobotParams.default()
    box = _tiny(0.0, force=1.0, torque=0.1)
    design = tune(robot, PoleSpec(omega_n=4.0, zeta=1.0), uncertainty=box, allow_saturation=True)
    x, y, theta = (
        dataclasses.replace(a, rho=a.rho * 1e-3, phi=a.phi * 1e-3) for a in design.gains.axes
    )
    weak_axes = (x, y, theta)
    weak = dataclasses.replace(
        design, gains=dataclasses.replace(design.gains, axes=weak_axes, spec={})
    )
    peaks = simulate_design(weak, robot, box, scenarios=["circle"])
    assert peaks.runs == 16
    assert np.any(peaks.s > np.array(weak.gains.column("phi")))


# ---------------------------------------------------------------------------------------
# Issue 21: the six certificates the simulator broke.

_GEAR_50: dict[str, Any] = {"gear_ratio": 50.0, "voltage_limit": 48.0}

ISSUE_ROWS: dict[str, tuple[dict[str, Any], UncertaintySpec, dict[str, Any]]] = {
    "default exact omega_n 1": ({}, EXACT, {"spec": PoleSpec(omega_n=1.0, zeta=1.0)}),
    "default exact omega_n 1 200 Hz": (
        {},
        EXACT,
        {"spec": PoleSpec(omega_n=1.0, zeta=1.0), "sample_time": 1 / 200},
    ),
    "default 0.02 % omega_n 1 200 Hz": (
        {},
        _tiny(2e-4),
        {"spec": PoleSpec(omega_n=1.0, zeta=1.0), "sample_time": 1 / 200},
    ),
    "R_a 2 ohm 0.02 % omega_n 4": (
        {"armature_resistance": 2.0},
        _tiny(2e-4),
        {"spec": PoleSpec(omega_n=4.0, zeta=1.0)},
    ),
    "gear 50 48 V exact omega_n 2": (_GEAR_50, EXACT, {"spec": PoleSpec(omega_n=2.0, zeta=1.0)}),
    "gear 50 48 V loads 2 N 0.2 N m omega_n 2 200 Hz": (
        _GEAR_50,
        _tiny(0.0, force=2.0, torque=0.2),
        {"spec": PoleSpec(omega_n=2.0, zeta=1.0), "sample_time": 1 / 200},
    ),
}
"""Issue 21's table: robot changes from the default, box, tune options.

At commit 97ffc54 (before the rewrite) all six certify and fail here: max |s| / Phi
105, 27.8, 3.08, 2.04, 269 and 1.23; steady error / bound up to 1.00, 1.03, 0.99, 0.13,
1.54 and 0.41.
"""


@pytest.mark.parametrize("row", list(ISSUE_ROWS))
def test_issue_21_rows_are_sound(row: str) -> None:
    changes, box, options = ISSUE_ROWS[row]
    robot = dataclasses.replace(RobotParams.default(), **changes)
    assert_sound(violations(robot, box, None, options))


README_BOX = UncertaintySpec(
    mass=0.05,
    inertia=0.05,
    torque_constant=0.02,
    armature_resistance=0.05,
    wheel_radius=0.01,
    force=1.0,
    torque=0.1,
)
"""The README's certified recipe (Known limitations): with ``--omega-n 4`` it certifies."""

_FOUR_WHEELS = {"wheel_angles": tuple(math.radians(a) for a in (45.0, 135.0, 225.0, 315.0))}
_ROUNDED_LAYOUT = {"wheel_angles": (0.0, 2.0944, 4.1888)}  # the README tutorial's comment

DESIGN_ROWS: dict[str, tuple[dict[str, Any], UncertaintySpec, dict[str, Any]]] = {
    "README recipe omega_n 4": ({}, README_BOX, {"spec": PoleSpec(omega_n=4.0, zeta=1.0)}),
    **{
        f"documented box omega_n {w:g}": (
            {},
            UncertaintySpec.default(),
            {"spec": PoleSpec(omega_n=w, zeta=1.0)},
        )
        for w in (2.0, 3.0, 4.0, 10.0)
    },
    "four wheels README box omega_n 3": (
        _FOUR_WHEELS,
        README_BOX,
        {"spec": PoleSpec(omega_n=3.0, zeta=1.0)},
    ),
    "four wheels exact omega_n 2 200 Hz": (
        _FOUR_WHEELS,
        EXACT,
        {"spec": PoleSpec(omega_n=2.0, zeta=1.0), "sample_time": 1 / 200},
    ),
    "rounded 120 deg layout README box omega_n 3": (
        _ROUNDED_LAYOUT,
        README_BOX,
        {"spec": PoleSpec(omega_n=3.0, zeta=1.0)},
    ),
}
"""Designs issue 21 wants certified (the README recipe, the documented box at omega_n
2-4, four-wheel and nearly symmetric layouts), and the default ``omega_n = 10``."""


@pytest.mark.slow
@pytest.mark.parametrize("row", list(DESIGN_ROWS))
def test_designs_the_issue_wants_certified_are_sound(row: str) -> None:
    changes, box, options = DESIGN_ROWS[row]
    robot = dataclasses.replace(RobotParams.default(), **changes)
    assert_sound(violations(robot, box, None, options, interior=4))


@pytest.mark.slow
@pytest.mark.parametrize("bound", ["voltage", "layer"])
@pytest.mark.parametrize("row", list(ISSUE_ROWS))
def test_issue_21_rows_are_sound_with_each_bound(row: str, bound: str) -> None:
    """The bound ``auto`` did not pick is a certificate too when asked for by name."""
    changes, box, options = ISSUE_ROWS[row]
    robot = dataclasses.replace(RobotParams.default(), **changes)
    assert_sound(violations(robot, box, None, {**options, "bound": bound}))


REVERSAL_TIMES = (0.5, 1.5, 3.0)
"""s: when :func:`reversing_loads` flip the load; 3.0 s is inside the last second, where
the steady bound must still hold."""

LOADED_ROWS = {
    "gear 50 48 V loads 2 N 0.2 N m omega_n 2 200 Hz": ISSUE_ROWS[
        "gear 50 48 V loads 2 N 0.2 N m omega_n 2 200 Hz"
    ],
    "README recipe omega_n 4": DESIGN_ROWS["README recipe omega_n 4"],
    "documented box omega_n 3": DESIGN_ROWS["documented box omega_n 3"],
}
"""Rows with loads, where a load that reverses drives the loop harder than a constant
(steady error up to 0.94 of the bound against 0.07 with constant loads, theta, gear 50)."""


@pytest.mark.slow
@pytest.mark.parametrize("row", list(LOADED_ROWS))
def test_loads_that_reverse_keep_the_certificate(row: str) -> None:
    changes, box, options = LOADED_ROWS[row]
    robot = dataclasses.replace(RobotParams.default(), **changes)
    assert_sound(violations(robot, box, reversing_loads(box, REVERSAL_TIMES), options))


def test_reversing_loads_stay_within_the_bounds() -> None:
    box = _tiny(0.0, force=2.0, torque=0.2)
    loads = reversing_loads(box, (1.0, 2.0))
    assert len(loads) == 32
    for constant, step in loads:
        assert isinstance(constant, ConstantLoad) and isinstance(step, StepLoad)
        before = np.array([constant.fx, constant.fy, constant.m])
        after = before + np.array([step.fx, step.fy, step.m])
        np.testing.assert_allclose(after, -before)
        assert math.hypot(after[0], after[1]) == pytest.approx(2.0)
        assert abs(after[2]) == pytest.approx(0.2)
    assert reversing_loads(EXACT, (1.0,)) == []


# ---------------------------------------------------------------------------------------
# A seeded table of random robots, boxes, sample rates and loads.


_RANDOM_BOXES = (0.0, 1e-4, 0.1, 2e-4, 1e-3, 0.0, 0.01, 0.03)
"""The relative spread of the box of case ``seed`` (exact to 10 %, tiny ones included)."""


def _random_case(seed: int) -> tuple[RobotParams, UncertaintySpec, dict[str, Any]]:
    """A robot within +-30 % of the default, a box from exact to 10 %, 200 Hz-5 kHz, loads.

    Mass, inertia, wheel radius, torque constant, resistance and gear ratio each within
    +-30 % of the default robot's, the voltage limit 24-48 V; the box's relative spread is
    ``_RANDOM_BOXES[seed % 8]``, its loads 0 (three cases in ten) or up to 2 N and 0.2 N m;
    the sample rate log-uniform in 200 Hz-5 kHz; ``omega_n`` in 1-5 rad/s, ``zeta = 1``.
    """
    rng = np.random.default_rng(seed)
    base = RobotParams.default()
    names = ("mass", "inertia", "wheel_radius", "torque_constant", "armature_resistance")
    changes: dict[str, Any] = {
        n: float(getattr(base, n) * rng.uniform(0.7, 1.3)) for n in (*names, "gear_ratio")
    }
    changes["voltage_limit"] = float(rng.uniform(24.0, 48.0))
    robot = dataclasses.replace(base, **changes, back_emf_constant=None)
    relative = _RANDOM_BOXES[seed % len(_RANDOM_BOXES)]
    loaded = rng.uniform() >= 0.3
    force = float(rng.uniform(0.0, 2.0)) if loaded else 0.0
    torque = float(rng.uniform(0.0, 0.2)) if loaded else 0.0
    box = _tiny(relative, force=force, torque=torque)
    rate = float(np.exp(rng.uniform(math.log(200.0), math.log(5000.0))))
    omega_n = float(rng.uniform(1.0, 5.0))
    return robot, box, {"spec": PoleSpec(omega_n=omega_n, zeta=1.0), "sample_time": 1 / rate}


RANDOM_SEEDS = (*range(8), 37, 43)
"""Seeds 0-7, and 37 and 43: of 40 further seeds (8-47, 35 certified) the two whose
certificates the simulator broke at commit 97ffc54, before the rewrite (max |s| / Phi
23.4 on an exact box at omega_n 1.43 and 361 Hz; 1.92 on a 0.02 % box at omega_n 2.80
and 775 Hz)."""


@pytest.mark.slow
@pytest.mark.parametrize("seed", RANDOM_SEEDS)
def test_random_designs_are_sound(seed: int) -> None:
    robot, box, options = _random_case(seed)
    assert_sound(violations(robot, box, None, options, interior=4))
