"""The guarantee of the switching bounds: for every plant in the box, |s| <= Phi (eqs. (49)-(52)).

An independent closed-loop simulation, written here from equations.md and not
from omni_toolbox.simulate: RK4 of omni_toolbox.model.state_derivative with the
voltage held over each sample (ZOH) and applied one sample late (computation
delay), the nominal-model linearisation of eq. (35) and the ISMC law of
eq. (52) with the surface of eq. (49) (integral by the rectangle rule). Ideal
sensing, no voltage saturation: the test checks that the command stays inside
the voltage range delta covers, and the velocity inside the envelope.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from design.tune import tune as design_tune
from design.uncertainty import RELATIVE_PARAMETERS, UncertaintySpec
from omni_toolbox import model
from omni_toolbox.params import RobotParams, stack_params
from omni_toolbox.scenarios import SCENARIOS


def tune(*args: Any, **kwargs: Any) -> Any:
    """``design.tune.tune`` that returns uncertified designs: these tests check other things."""
    return design_tune(*args, **{"allow_saturation": True, **kwargs})


def _load(t: float, force: float, torque: float, signs: np.ndarray) -> np.ndarray:
    """A world-frame load inside the box: a slowly turning force and a switching moment."""
    fx, fy = force * np.cos(2.0 * t), force * np.sin(2.0 * t)
    moment = torque * np.sign(np.sin(3.0 * t) + 1e-12)
    return signs[:, None] * np.array([fx, fy, moment])[None, :]


def _simulate(design, nominal, robots, scenario, offset, box, duration=None):  # type: ignore[no-untyped-def]
    gains = design.gains
    ts = gains.sample_time
    kp, kd = np.array(gains.column("kp")), np.array(gains.column("kd"))
    rho, phi = np.array(gains.column("rho")), np.array(gains.column("phi"))
    case = SCENARIOS[scenario]
    batch = stack_params(robots)
    count = len(robots)
    signs = np.where(np.arange(count) % 2 == 0, 1.0, -1.0)
    steps = round((duration or case.duration) / ts)
    ref0 = case.trajectory.evaluate(0.0)
    state = np.tile(np.concatenate([ref0.pose - offset, ref0.velocity]), (count, 1))
    e0 = ref0.pose - state[:, :3]
    de0 = ref0.velocity - state[:, 3:]
    integral = np.zeros((count, 3))
    held = None
    peaks = {"s": np.zeros(3), "e": np.zeros(3), "v": np.zeros(3), "u": 0.0}
    for k in range(steps):
        t = k * ts
        ref = case.trajectory.evaluate(t)
        pose, velocity = state[:, :3], state[:, 3:]
        e = ref.pose - pose  # eq. (30)
        de = ref.velocity - velocity
        s = de + kd * e + kp * integral - kd * e0 - de0  # eq. (49)
        u = -kp * e - kd * de - rho * np.clip(s / phi, -1.0, 1.0)  # eq. (52)
        damping, _ = model.dynamics_matrices(nominal, pose[:, 2])
        allocation = model.input_allocation(nominal, pose[:, 2])
        wanted = ref.acceleration - np.einsum("bij,bj->bi", damping, velocity) - u
        command = np.einsum("bij,bj->bi", allocation, wanted)  # eq. (35)
        peaks["s"] = np.maximum(peaks["s"], np.max(np.abs(s), axis=0))
        peaks["e"] = np.maximum(peaks["e"], np.max(np.abs(e), axis=0))
        peaks["v"] = np.maximum(peaks["v"], np.max(np.abs(velocity), axis=0))
        peaks["u"] = max(peaks["u"], float(np.max(np.abs(command))))
        applied = command if held is None else held  # one sample of computation delay
        held = command
        load = _load(t, box.force, box.torque, signs)
        k1 = model.state_derivative(batch, state, applied, load)
        k2 = model.state_derivative(batch, state + 0.5 * ts * k1, applied, load)
        k3 = model.state_derivative(batch, state + 0.5 * ts * k2, applied, load)
        k4 = model.state_derivative(batch, state + ts * k3, applied, load)
        state = state + ts / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        integral = integral + ts * e
    return peaks


def _interior(nominal: RobotParams, box: UncertaintySpec, count: int) -> list[RobotParams]:
    """Random plants strictly inside the box (the corners are not the only worst cases)."""
    rng = np.random.default_rng(5)
    return [
        box.perturb(nominal, {n: rng.uniform(-1, 1) for n in RELATIVE_PARAMETERS})
        for _ in range(count)
    ]


@pytest.mark.slow
@pytest.mark.parametrize("bound", ["voltage", "layer"])
@pytest.mark.parametrize("scenario", ["line", "circle"])
def test_every_corner_keeps_s_inside_the_boundary_layer_and_e_inside_its_bound(
    scenario: str, bound: str
) -> None:
    nominal = RobotParams.default()
    box = UncertaintySpec.default()
    design = tune(nominal, uncertainty=box, bound=bound)  # type: ignore[arg-type]
    robots = [r for r in box.corners(nominal) for _ in range(2)]  # both load signs
    robots += _interior(nominal, box, 16)
    peaks = _simulate(design, nominal, robots, scenario, np.zeros(3), box)
    phi = np.array(design.gains.column("phi"))
    error_bound = np.array([a.bounds.error_bound for a in design.axes])
    # Preconditions: no saturation; for "voltage", the velocity inside the envelope
    # ("layer" keeps e' inside its loop and needs only the reference envelope).
    assert peaks["u"] <= nominal.voltage_limit
    if bound == "voltage":
        assert np.all(peaks["v"] <= np.array(design.perturbation.velocity_envelope))
    assert np.all(peaks["s"] <= phi)
    assert np.all(peaks["e"] <= error_bound)
    # The bound is not vacuous: the switching term is working in the layer.
    assert np.all(peaks["s"] > 1e-3 * phi)


@pytest.mark.slow
def test_the_voltage_guarantee_holds_from_a_small_initial_error() -> None:
    """s(0) = 0 for any initial error (eq. (49)); "layer" assumes rest on the reference."""
    nominal = RobotParams.default()
    box = UncertaintySpec.default()
    design = tune(nominal, uncertainty=box)
    robots = [r for r in box.corners(nominal) for _ in range(2)]
    peaks = _simulate(
        design, nominal, robots, "circle", np.array([0.002, -0.002, 0.002]), box, duration=1.5
    )
    assert peaks["u"] <= nominal.voltage_limit
    assert np.all(peaks["s"] <= np.array(design.gains.column("phi")))


@pytest.mark.slow
def test_a_too_small_rho_lets_s_leave_the_layer() -> None:
    """The oracle can fail: with rho far below delta the same corners break |s| <= Phi."""
    import dataclasses

    nominal = RobotParams.default()
    box = UncertaintySpec.default()
    design = tune(nominal, uncertainty=box)
    weak = tuple(
        dataclasses.replace(a, rho=a.rho * 1e-3, phi=a.phi * 1e-3) for a in design.gains.axes
    )
    # Gains refuse rho below the delta their [spec] records, so these carry no record.
    weak_gains = dataclasses.replace(design.gains, axes=weak, spec={})
    weak_design = dataclasses.replace(design, gains=weak_gains)
    robots = [r for r in box.corners(nominal) for _ in range(2)]
    peaks = _simulate(weak_design, nominal, robots, "circle", np.zeros(3), box, duration=1.0)
    assert np.any(peaks["s"] > np.array(weak_design.gains.column("phi")))
