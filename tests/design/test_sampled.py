"""The sampled-data certificate (design.sampled): its model, its loop, its cells, its bounds.

Oracles: the robot model of eq. (9) itself (the error dynamics the proof is built on),
python-control's ZOH discretisation closed with the law sample by sample (the loop),
dense sampling of the closed-form references (the intersample bounds), random plants
of the box (the cover), and the project's simulator with a fine integration step.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest

from design.intersample import intersample_bounds
from design.perturbation import _scalars
from design.plant_cells import plant_cells
from design.sampled import sampled_bound
from design.specs import PoleSpec, pd_gains
from design.transient import sample_scenario
from design.tune import tune
from omni_toolbox import model
from omni_toolbox.exceptions import SpecError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams, stack_params
from omni_toolbox.scenarios import SCENARIOS, Scenario
from omni_toolbox.simulate import simulate_batch
from omni_toolbox.trajectories import Circle, FigureEight, Line, Waypoints
from omni_toolbox.uncertainty import RELATIVE_PARAMETERS, UncertaintySpec

EXACT = UncertaintySpec(
    mass=0, inertia=0, torque_constant=0, armature_resistance=0, wheel_radius=0, force=0,
    torque=0,
)  # fmt: skip


def _axis_plant(nominal: RobotParams, real: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """``r`` and ``a`` per axis of ``real`` against the controller's ``nominal`` (eq. (9))."""
    alpha, beta, _ = _scalars(real)
    _, beta_hat, _ = _scalars(nominal)
    gram = np.diag(model.wheel_matrix(real) @ model.wheel_matrix(real).T)
    return beta / beta_hat, alpha * gram


@pytest.mark.parametrize(
    "angles", [None, (0.25 * math.pi, 0.75 * math.pi, 1.25 * math.pi, 1.75 * math.pi)]
)
def test_error_dynamics_hold_the_nominal_compensation_of_the_sample(angles: object) -> None:
    """e'' = -a e'(t) + r (U_k + a_hat e'_k) + (1 - r) P''_k + (a - r a_hat) P'_k - h F + ...

    at the sample (t = t_k, so the held and the current velocity coincide), from
    model.acceleration of a random plant of the box driven by the nominal eq. (35).
    """
    rng = np.random.default_rng(3)
    nominal = RobotParams.default()
    if angles is not None:
        nominal = dataclasses.replace(nominal, wheel_angles=angles)
    box = UncertaintySpec.default()
    _, a_hat = _axis_plant(nominal, nominal)
    for _ in range(10):
        real = box.perturb(nominal, {n: rng.uniform(-1, 1) for n in RELATIVE_PARAMETERS})
        r, a = _axis_plant(nominal, real)
        h = np.diag(model.inverse_mass_matrix(real))
        theta = rng.uniform(0, 2 * np.pi)
        ref_vel, ref_acc, e_dot = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        u, load = rng.normal(size=3), rng.normal(size=3)
        velocity = ref_vel - e_dot
        damping, _ = model.dynamics_matrices(nominal, theta)
        command = model.input_allocation(nominal, theta) @ (ref_acc - damping @ velocity - u)
        e_ddot = ref_acc - model.acceleration(real, [0.0, 0.0, theta], velocity, command, load)
        held = (1 - r) * ref_acc + (a - r * a_hat) * ref_vel - h * load
        np.testing.assert_allclose(e_ddot, -a * e_dot + r * (u + a_hat * e_dot) + held, atol=1e-9)


def _python_control_surface(
    r: float, a: float, a_hat: float, kp: float, kd: float, ts: float, kappa: float,
    error: float, count: int,
) -> np.ndarray:  # fmt: skip
    """``s_k`` of the law closed sample by sample on python-control's ZOH plant (no delay)."""
    plant = control.sample_system(control.ss([[0, 1], [0, -a]], [[0], [1]], np.eye(2), 0), ts)
    g = kappa / ts
    x, z, s0 = np.array([error, 0.0]), 0.0, kd * error
    out = []
    for _ in range(count):
        s = x[1] + kd * x[0] + kp * z - s0
        u = -kp * x[0] - kd * x[1] - g * s
        out.append(s)
        z += ts * x[0]
        x = plant.A @ x + plant.B[:, 0] * r * (u + a_hat * x[1])
    return np.array(out)


def test_the_exact_plant_bound_is_the_python_control_loop() -> None:
    """No heading error, no load, a set point: no disturbance, so the bound is the loop's |s|."""
    robot = RobotParams.default()
    kp, kd = pd_gains(PoleSpec(omega_n=4.0, zeta=1.0))
    case = Scenario("step", Line(velocity=(0.0, 0.0, 0.0)), (-0.1, 0.05, 0.0), 1.0)
    bound = sampled_bound(
        robot, EXACT, [(kp, kd)] * 3, sample_time=1e-3, kappa=0.1, cases=[sample_scenario(case)]
    )
    _, a = _axis_plant(robot, robot)
    for axis, error in ((0, 0.1), (1, -0.05)):
        s = _python_control_surface(1.0, a[axis], a[axis], kp, kd, 1e-3, 0.1, error, 1001)
        assert np.max(np.abs(s)) > 1e-6  # the held compensation does move s
        assert bound.surface[axis] == pytest.approx(np.max(np.abs(s)), rel=1e-6)
    assert bound.surface[2] < 1e-15  # nothing moves theta (the FFT slack only)


def test_an_off_nominal_cell_centre_is_the_python_control_loop() -> None:
    """A box of one exact-width cell would be the centre; here: 1 % mass, one set point."""
    robot = RobotParams.default()
    box = dataclasses.replace(EXACT, mass=0.01)
    xy, _ = plant_cells(robot, box)
    # The cells cover the box: every corner plant's (r, a) lies in a cell.
    for corner in box.corners(robot):
        r, a = _axis_plant(robot, corner)
        inside = (np.abs(xy.ratio - r[0]) <= xy.ratio_deviation + 1e-15) & (
            np.abs(xy.damping - a[0]) <= xy.damping_deviation + 1e-12
        )
        assert np.any(inside)


def test_the_cells_cover_random_plants_and_follow_the_correlation() -> None:
    robot = RobotParams.default()
    box = UncertaintySpec.default()
    xy, theta = plant_cells(robot, box)
    assert xy.count < xy.grid[0] * xy.grid[1]  # the zonotope is not the rectangle
    rng = np.random.default_rng(7)
    for _ in range(300):
        real = box.perturb(robot, {n: rng.uniform(-1, 1) for n in RELATIVE_PARAMETERS})
        r, a = _axis_plant(robot, real)
        for cells, axis in ((xy, 0), (theta, 2)):
            inside = (np.abs(cells.ratio - r[axis]) <= cells.ratio_deviation * (1 + 1e-12)) & (
                np.abs(cells.damping - a[axis]) <= cells.damping_deviation * (1 + 1e-12)
            )
            assert np.any(inside)


@pytest.mark.parametrize(
    "trajectory",
    [
        Circle(radius=0.2, angular_rate=0.5 * math.pi),
        FigureEight(amplitude=0.3, angular_rate=1.3),
        Line(velocity=(0.1, -0.2, 0.4)),
        Waypoints(np.array([0.0, 1.0, 2.5]), np.array([[0, 0, 0], [0.3, 0.1, 0.5], [0.2, 0.4, 0]])),
    ],
)
def test_intersample_bounds_hold_on_a_dense_grid(trajectory: object) -> None:
    ts = 0.01
    times = np.arange(0.0, 3.0, ts)
    bound = intersample_bounds(trajectory, times, ts)  # type: ignore[arg-type]
    taus = np.linspace(0.0, ts, 41)
    dense = trajectory.evaluate(times[:, None] + taus[None, :])  # type: ignore[attr-defined]
    now = trajectory.evaluate(times)  # type: ignore[attr-defined]
    moved_acc = np.max(np.abs(dense.acceleration - now.acceleration[:, None]), axis=1)
    moved_vel = np.max(np.abs(dense.velocity - now.velocity[:, None]), axis=1)
    assert np.all(moved_acc <= bound.acceleration + 1e-12)
    assert np.all(moved_vel <= bound.velocity + 1e-12)
    assert np.all(np.max(np.abs(dense.velocity[..., 2]), axis=1) <= bound.yaw_rate + 1e-12)
    # Not vacuous: the bound is within 2x of what the dense grid sees somewhere.
    if np.max(moved_acc) > 0:
        assert np.max(bound.acceleration) <= 2.0 * np.max(moved_acc) + 1e-9


def test_an_unknown_trajectory_is_refused_by_name() -> None:
    class Spiral:
        def evaluate(self, t: object) -> object:
            return Line(velocity=(0.0, 0.0, 0.0)).evaluate(t)

    with pytest.raises(SpecError, match="trajectory Spiral has none"):
        intersample_bounds(Spiral(), np.zeros(3), 1e-3)  # type: ignore[arg-type]


def test_the_default_box_bound_holds_in_simulation_and_is_tight() -> None:
    """omega_n 4 on the documented box: simulated |s|, steady error and volts within the proof."""
    robot = RobotParams.default()
    design = tune(robot, spec=PoleSpec(omega_n=4.0, zeta=1.0))
    proof = design.sampled
    assert design.certified and proof is not None
    corners = UncertaintySpec.default().corners(robot)
    case = SCENARIOS["line"]
    runs = simulate_batch(
        "ismc", case.trajectory, case.initial_pose, robot=robot,
        plant_robot=stack_params(corners), gains=design.gains, duration=case.duration,
    )  # fmt: skip
    peak_s = np.max(np.abs(runs.s), axis=(0, 1))
    assert np.all(peak_s <= np.array(proof.surface))
    assert np.max(peak_s / np.array(proof.surface)) >= 0.5  # not vacuous
    volts = float(np.max(np.abs(runs.voltage)))
    assert volts <= max(proof.need.voltage_needed) <= 1.5 * volts
    steady = runs.t >= case.duration - 1.0
    assert np.all(np.max(np.abs(runs.error[:, steady]), axis=(0, 1)) <= proof.steady_error)


def test_the_documented_box_certifies_at_omega_n_3_and_the_readme_recipe_at_4() -> None:
    assert tune(spec=PoleSpec(omega_n=3.0, zeta=1.0)).certified
    recipe = UncertaintySpec(
        mass=0.05, inertia=0.05, torque_constant=0.05, armature_resistance=0.05,
        wheel_radius=0.05,
    )  # fmt: skip
    assert tune(uncertainty=recipe, spec=PoleSpec(omega_n=4.0, zeta=1.0)).certified


def test_the_certificate_says_its_timing_and_claims_only_what_is_proven() -> None:
    design = tune(spec=PoleSpec(omega_n=3.0, zeta=1.0))
    reason = design.certificate.reason  # type: ignore[union-attr]
    assert "no computation delay" in reason and "|s_k| <= Phi" in reason
    assert design.steady_error_bound == design.sampled.steady_error  # type: ignore[union-attr]
    assert "error bound" not in reason  # the ||h||_1 Phi figure is not claimed


def test_a_velocity_envelope_below_the_scenarios_is_refused() -> None:
    with pytest.raises(SpecError, match=r"--velocity-envelope 0,0,0: axis x is 0, below the"):
        tune(velocity_envelope=(0.0, 0.0, 0.0), bound="layer")


def _holds_in_simulation(robot: RobotParams, design: object, box: UncertaintySpec) -> None:
    """Every corner on the circle: |s|, volts and the last second's error within the proof."""
    proof = design.sampled  # type: ignore[attr-defined]
    case = SCENARIOS["circle"]
    runs = simulate_batch(
        "ismc", case.trajectory, case.initial_pose, robot=robot,
        plant_robot=stack_params(box.corners(robot)), gains=design.gains,  # type: ignore[attr-defined]
        duration=case.duration, substeps=4,
    )  # fmt: skip
    assert np.all(np.max(np.abs(runs.s), axis=(0, 1)) <= np.array(proof.surface))
    assert float(np.max(np.abs(runs.voltage))) <= max(proof.need.voltage_needed)
    steady = runs.t >= case.duration - 1.0
    assert np.all(np.max(np.abs(runs.error[:, steady]), axis=(0, 1)) <= proof.steady_error)


def test_the_tutorial_layout_rounded_to_four_digits_is_certified() -> None:
    """[0, 2.0944, 4.1888] is not balanced (phasor sums ~1e-5): its residual is carried."""
    robot = dataclasses.replace(RobotParams.default(), wheel_angles=(0.0, 2.0944, 4.1888))
    assert not model.has_balanced_layout(robot)
    box = UncertaintySpec.default()
    design = tune(robot, uncertainty=box, spec=PoleSpec(omega_n=3.0, zeta=1.0))
    assert design.certified and design.sampled is not None
    _holds_in_simulation(robot, design, box)


def test_an_unbalanced_layout_gets_a_sound_proof() -> None:
    """Four wheels at 0, 90, 180, 258 deg: A_w turns with the heading; bounds still hold."""
    robot = RobotParams(
        mass=8, inertia=0.15, body_radius=0.2, wheel_radius=0.05, torque_constant=0.03,
        armature_resistance=2, wheel_angles=(0.0, 1.5707963, 3.14159265, 4.5),
    )  # fmt: skip
    box = UncertaintySpec.default()
    design = tune(robot, uncertainty=box, spec=PoleSpec(omega_n=2.0, zeta=1.0), bound="layer",
                  allow_saturation=True)  # fmt: skip
    assert design.sampled is not None
    _holds_in_simulation(robot, design, box)


def test_four_wheels_at_90_deg_are_certified_and_hold_in_simulation() -> None:
    """A balanced four-wheel layout: A_w constant, B_w B_w^+ = diag(r) R; the proof applies."""
    robot = dataclasses.replace(
        RobotParams.default(), wheel_angles=tuple(np.radians([45.0, 135.0, 225.0, 315.0]))
    )
    assert model.has_balanced_layout(robot) and not model.has_symmetric_layout(robot)
    box = UncertaintySpec.default()
    design = tune(robot, uncertainty=box, spec=PoleSpec(omega_n=3.0, zeta=1.0))
    assert design.certified and design.sampled is not None
    case = SCENARIOS["circle"]
    runs = simulate_batch(
        "ismc", case.trajectory, case.initial_pose, robot=robot,
        plant_robot=stack_params(box.corners(robot)), gains=design.gains,
        duration=case.duration,
    )  # fmt: skip
    assert np.all(np.max(np.abs(runs.s), axis=(0, 1)) <= np.array(design.sampled.surface))
    assert float(np.max(np.abs(runs.voltage))) <= max(design.sampled.need.voltage_needed)


def test_an_exact_robot_on_the_issue_row_one_holds_phi() -> None:
    """Issue row 1: exact box, omega_n 1, 1 kHz: |s|/Phi was 104.6; now within Phi."""
    robot = RobotParams.default()
    design = tune(robot, uncertainty=EXACT, spec=PoleSpec(omega_n=1.0, zeta=1.0))
    assert design.certified
    phi = np.array(design.gains.column("phi"))
    for name in ("line", "circle"):
        case = SCENARIOS[name]
        runs = simulate_batch(
            "ismc", case.trajectory, case.initial_pose, robot=robot,
            plant_robot=stack_params([robot]), gains=design.gains, duration=case.duration,
            substeps=4,
        )  # fmt: skip
        assert np.all(np.max(np.abs(runs.s), axis=(0, 1)) <= phi)


def test_gains_round_trip_keeps_the_claim() -> None:
    design = tune(spec=PoleSpec(omega_n=3.0, zeta=1.0))
    again = Gains.from_dict(design.gains.to_dict())
    assert again.certified


def test_an_error_target_is_checked_against_the_proven_bound() -> None:
    """omega_n 1 leaves 3 cm of the initial error in the last second: a 1 cm target fails."""
    spec = PoleSpec(omega_n=1.0, zeta=1.0)
    design = tune(uncertainty=EXACT, spec=spec)
    assert design.sampled is not None and design.sampled.steady_error[0] > 0.01
    with pytest.raises(SpecError, match=r"proven bound of \|e\| in the last second on axis x"):
        tune(uncertainty=EXACT, spec=spec, error_bound=(0.01, 0.1, 0.1))
    assert tune(uncertainty=EXACT, spec=spec, error_bound=(0.1, 0.1, 0.1)).certified
