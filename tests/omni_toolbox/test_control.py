"""Step-by-step controllers: interface, batching and agreement with the laws."""

from __future__ import annotations

import numpy as np
import pytest

from omni_toolbox import laws
from omni_toolbox.control import ISMC, PID, Controller, SlidingMode, make_controller
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default()


def test_default_sample_period_is_one_kilohertz() -> None:
    assert ISMC(ROBOT).sample_time == 1e-3


@pytest.mark.parametrize("kind", laws.LAW_KINDS)
def test_a_batch_advances_like_separate_controllers(kind: laws.LawKind) -> None:
    rng = np.random.default_rng(0)
    batch = 4
    pose = rng.normal(size=(batch, 3)) * 0.1
    velocity = rng.normal(size=(batch, 3)) * 0.1
    ref = rng.normal(size=(batch, 9)) * 0.05
    together = make_controller(kind, ROBOT, GAINS)
    together.reset(pose, velocity, ref)
    singles = [make_controller(kind, ROBOT, GAINS) for _ in range(batch)]
    for i, single in enumerate(singles):
        single.reset(pose[i], velocity[i], ref[i])
    for k in range(3):
        moved = pose + 0.01 * k
        out = together.step(k * 1e-3, moved, velocity, ref[:, :3], ref[:, 3:6], ref[:, 6:])
        for i, single in enumerate(singles):
            one = single.step(k * 1e-3, moved[i], velocity[i], ref[i, :3], ref[i, 3:6], ref[i, 6:])
            np.testing.assert_allclose(out.voltage[i], one.voltage[0], rtol=1e-14)
            np.testing.assert_allclose(out.s[i], one.s[0], rtol=1e-14, atol=1e-16)
    assert together.state is not None
    assert together.state.shape == (batch, laws.state_size(kind))


def test_step_matches_the_baked_law() -> None:
    rng = np.random.default_rng(1)
    pose, velocity, ref = (
        rng.normal(size=3) * 0.1,
        rng.normal(size=3) * 0.1,
        rng.normal(size=9) * 0.1,
    )
    controller = PID(ROBOT, GAINS)
    state = np.array([0.01, -0.02, 0.005])
    out, new_state = controller.advance(state, pose, velocity, ref)
    law = laws.law_function("pid", ROBOT, GAINS)
    voltage, _, x_next, e, e_dot, u = (
        np.asarray(v).ravel() for v in law(state, pose, velocity, ref)
    )
    np.testing.assert_allclose(out.voltage[0], voltage, rtol=1e-14)
    np.testing.assert_allclose(new_state[0], x_next, rtol=1e-14)
    np.testing.assert_allclose(out.e[0], e)
    np.testing.assert_allclose(out.e_dot[0], e_dot)
    np.testing.assert_allclose(out.u[0], u, rtol=1e-14)


def test_ismc_reset_puts_the_state_on_the_surface() -> None:
    controller = ISMC(ROBOT, GAINS)
    ref = np.array([0.1, -0.1, 0.2, 0.16, 0.2, 0.0, 0.0, 0.0, 0.0])
    controller.reset(np.zeros(3), np.zeros(3), ref)
    out = controller.step(0.0, np.zeros(3), np.zeros(3), ref[:3], ref[3:6], ref[6:])
    np.testing.assert_allclose(out.s, 0.0, atol=1e-15)


@pytest.mark.parametrize(("kind", "cls"), [("ismc", ISMC), ("pid", PID), ("smc", SlidingMode)])
def test_each_class_runs_the_law_of_its_kind(kind: laws.LawKind, cls: type[Controller]) -> None:
    # Every class against the baked law of its own kind: a class wired to another
    # law (or to the wrong state size) fails here.
    rng = np.random.default_rng(7)
    pose, velocity, ref = rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.1, rng.normal(size=9)
    controller = make_controller(kind, ROBOT, GAINS)
    assert type(controller) is cls
    controller.reset(pose, velocity, ref)
    out = controller.step(0.0, pose + 0.02, velocity, ref[:3], ref[3:6], ref[6:])
    x0 = laws.initial_state_function(kind, ROBOT, GAINS)(pose, velocity, ref)
    voltage, s, *_ = laws.law_function(kind, ROBOT, GAINS)(x0, pose + 0.02, velocity, ref)
    np.testing.assert_allclose(out.voltage[0], np.asarray(voltage).ravel(), rtol=1e-13)
    np.testing.assert_allclose(out.s[0], np.asarray(s).ravel(), rtol=1e-13, atol=1e-15)


def test_errors() -> None:
    with pytest.raises(ParameterError, match="step called before reset"):
        ISMC(ROBOT).step(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ParameterError, match="controller must be one of"):
        make_controller("lqr", ROBOT)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"pose must have shape \(3,\) or \(B, 3\)"):
        ISMC(ROBOT).reset(np.zeros(2), np.zeros(3), np.zeros(9))


@pytest.mark.parametrize("kind", ["ismc", "pid"])
def test_the_controllers_wrap_the_heading_error(kind: laws.LawKind) -> None:
    # (theta, theta_des) = (pi - 0.01, -pi + 0.01) acts like (pi - 0.01, pi + 0.01).
    pose = np.array([0.0, 0.0, np.pi - 0.01])
    outputs = []
    for theta_des in (-np.pi + 0.01, np.pi + 0.01):
        controller = make_controller(kind, ROBOT, GAINS)
        ref = np.array([0.01, 0.0, theta_des, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0])
        controller.reset(pose, np.zeros(3), ref)
        outputs.append(controller.step(0.0, pose, np.zeros(3), ref[:3], ref[3:6], ref[6:]))
    wrapped, plain = outputs
    np.testing.assert_allclose(wrapped.voltage, plain.voltage, rtol=0, atol=1e-12)
    np.testing.assert_allclose(wrapped.s, plain.s, rtol=0, atol=1e-12)
    assert wrapped.e[0, 2] == pytest.approx(0.02, abs=1e-12)
