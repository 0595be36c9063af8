"""Certified designs confirmed by the simulator: every corner of the box, both paper scenarios.

For a design ``tune`` certifies, on each paper scenario from its initial pose
(at rest), with the box's loads applied at their bounds (both signs), at every
corner of the box, with ideal sensing: ``|s| <= Phi`` at every sample, the
steady error (last second) within the proven ``steady_error_bound``, and no wheel
above the voltage the certificate says it needs (so none saturates).
The simulator (``omni_toolbox.simulate``) is independent of the design code.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from design.specs import PoleSpec
from design.start import shaped_scenario
from design.tune import tune
from omni_toolbox.disturbances import ConstantLoad
from omni_toolbox.exceptions import SpecError
from omni_toolbox.params import RobotParams, stack_params
from omni_toolbox.scenarios import SCENARIOS
from omni_toolbox.simulate import simulate_batch
from omni_toolbox.uncertainty import UncertaintySpec

SMALL = UncertaintySpec(
    mass=0.05,
    inertia=0.05,
    torque_constant=0.02,
    armature_resistance=0.05,
    wheel_radius=0.01,
    force=1.0,
    torque=0.1,
)
# The box of the "layer bound loses the transient" case, on drives that never saturate.
TRANSIENT_BOX = UncertaintySpec(
    mass=0.2,
    inertia=0.2,
    torque_constant=0.1,
    armature_resistance=0.1,
    wheel_radius=0.02,
    force=0.0,
    torque=0.0,
)


def _confirm(robot: RobotParams, box: UncertaintySpec, **options: object) -> None:
    design = tune(robot, uncertainty=box, **options)  # type: ignore[arg-type]
    assert design.certified, design.certificate
    corners = box.corners(robot)
    phi = np.array(design.gains.column("phi"))
    bound = np.array(design.steady_error_bound)
    need = np.array(design.certificate.voltage_needed)  # type: ignore[union-attr]
    loads = [
        ConstantLoad(fx=sign * box.force, fy=-sign * box.force / 2, m=sign * box.torque)
        for sign in (1.0, -1.0)
    ]
    joins = dict(zip(design.scenarios, design.join_times, strict=False))
    for name in ("line", "circle"):
        case = SCENARIOS[name]
        if design.start == "shaped":  # the reference the design was certified for
            case = shaped_scenario(case, joins[name])
        for load in loads:
            runs = simulate_batch(
                "ismc",
                case.trajectory,
                case.initial_pose,
                robot=robot,
                plant_robot=stack_params(corners),
                gains=design.gains,
                disturbances=[[load]] * len(corners),
                duration=case.duration,
            )
            assert np.all(np.max(np.abs(runs.s), axis=(0, 1)) <= phi), name
            steady = runs.t >= case.duration - 1.0
            assert np.all(np.max(np.abs(runs.error[:, steady]), axis=(0, 1)) <= bound), name
            assert np.all(np.max(np.abs(runs.voltage), axis=(0, 1)) <= need), name
            assert np.max(np.abs(runs.voltage)) < robot.voltage_limit
            # Not vacuous: the box's plants do move s.
            assert np.max(np.abs(runs.s)) > 1e-3 * float(np.min(phi))


@pytest.mark.slow
def test_layer_bound_with_the_transient_holds_where_theta_des_is_constant() -> None:
    """Theta starts 9.26 deg (line) and 8.1 deg (circle) off: rho_theta must not be 0."""
    robot = dataclasses.replace(RobotParams.default(), voltage_limit=1e6)
    design = tune(robot, uncertainty=TRANSIENT_BOX, bound="layer")
    rho, phi = design.gains.column("rho"), design.gains.column("phi")
    assert rho[2] > 0.0 and phi[2] > 0.0
    _confirm(robot, TRANSIENT_BOX, bound="layer")


@pytest.mark.slow
def test_a_certified_default_robot_design_holds_with_the_loads() -> None:
    """The default robot with a small box at omega_n = 4: auto certifies (layer bound)."""
    _confirm(RobotParams.default(), SMALL, spec=PoleSpec(omega_n=4.0, zeta=1.0))


@pytest.mark.slow
def test_the_shaped_start_at_the_papers_bandwidth_holds_on_the_documented_box() -> None:
    """omega_n = 10 from the step start needs 63 V; from the shaped start it certifies, and
    every corner of the documented box, with its loads, keeps |s| <= Phi and every wheel
    below the limit and below the certified need (24 V)."""
    robot, box = RobotParams.default(), UncertaintySpec.default()
    spec = PoleSpec(omega_n=10.0, zeta=1.0)
    assert not tune(robot, uncertainty=box, spec=spec, allow_saturation=True).certified
    design = tune(robot, uncertainty=box, spec=spec, start="shaped")
    assert design.certified and design.initial_error == pytest.approx((0, 0, 0), abs=1e-12)
    assert len(design.join_times) == 2 and design.gains.spec["start"] == "shaped"
    _confirm(robot, box, spec=spec, start="shaped")


# Model exact, tiny loads: the voltage bound's delta is tiny, but the sampled surface
# still carries the PD transient of the initial error (not proportional to delta).
TINY_BOX = UncertaintySpec(
    mass=0.0,
    inertia=0.0,
    torque_constant=0.0,
    armature_resistance=0.0,
    wheel_radius=0.0,
    force=0.01,
    torque=0.001,
)


def test_the_voltage_bound_does_not_certify_the_sampled_transient() -> None:
    """Its Phi (2e-5 m/s) was exceeded 40-fold on the nominal plant: it must not certify."""
    spec = PoleSpec(omega_n=5.0, zeta=1.0)
    with pytest.raises(SpecError, match=r"voltage bound not certified: Phi = .* below the proven"):
        tune(uncertainty=TINY_BOX, spec=spec, bound="voltage")
    design = tune(uncertainty=TINY_BOX, spec=spec, bound="voltage", allow_saturation=True)
    assert not design.certified and design.certificate.refused


def test_auto_on_a_tiny_box_certifies_only_what_holds() -> None:
    """auto falls to the layer bound, and the simulator confirms |s| <= Phi there."""
    spec = PoleSpec(omega_n=5.0, zeta=1.0)
    design = tune(uncertainty=TINY_BOX, spec=spec)
    assert design.bound_method == "layer"
    assert design.bound_reason == "auto: the first bound that certifies"
    _confirm(RobotParams.default(), TINY_BOX, spec=spec)


def test_the_need_is_checked_against_the_voltage_delta_covers() -> None:
    """delta sized for |u| <= 0.5 V: the need must be checked against 0.5 V, not 24 V."""
    design = tune(voltage=0.5, bound="voltage", allow_saturation=True)
    assert design.certificate.voltage_limit == 0.5
    assert not design.certified
    assert max(design.certificate.voltage_needed) > 0.5


def test_the_steady_bound_carries_what_the_pd_transient_leaves() -> None:
    """omega_n = 2: the initial error has not died out in the last second of the line."""
    box = dataclasses.replace(TINY_BOX, force=2.0, torque=0.2)
    robot = RobotParams.default()
    design = tune(robot, uncertainty=box, spec=PoleSpec(omega_n=2.0, zeta=1.0))
    assert design.certified
    printed = np.array(design.steady_error_bound)
    phi_only = np.array([axis.bounds.error_bound for axis in design.axes])
    for name in ("line", "circle"):
        case = SCENARIOS[name]
        runs = simulate_batch(
            "ismc",
            case.trajectory,
            case.initial_pose,
            robot=robot,
            plant_robot=stack_params([robot]),
            gains=design.gains,
            disturbances=[[]],
            duration=case.duration,
        )
        steady = runs.t >= case.duration - 1.0
        error = np.max(np.abs(runs.error[:, steady]), axis=(0, 1))
        assert np.all(error <= printed), name
        # Not vacuous: ||h||_1 Phi alone does not hold here (4.0 mm against 1.5 mm on y).
        assert np.any(error > phi_only), name
