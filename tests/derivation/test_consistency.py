"""The lambdified symbolic model against omni_toolbox.model at random robots (hypothesis).

Models are derived for symbolic wheel angles d_1..d_n and lambdified once per
module, so one compiled model covers every random layout with n wheels.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from derivation.consistency import (
    LambdifiedModel,
    compare_coefficients,
    compare_jacobian,
    compare_matrices,
    lambdify_model,
    relative_error,
)
from derivation.model import derive
from omni_toolbox import model as numeric
from omni_toolbox.exceptions import NotApplicableError, ShapeError
from omni_toolbox.params import RobotParams
from tests.conftest import angles_rad, robots, vectors3

TOLERANCE = 1e-12
# Central differences in omni_toolbox.model; their truncation and rounding error is ~1e-9.
FD_TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def by_wheels() -> dict[int, LambdifiedModel]:
    return {
        n: lambdify_model(derive(wheel_angles=sp.symbols(f"d_1:{n + 1}", real=True)))
        for n in (3, 4, 5)
    }


@pytest.fixture(scope="module")
def paper() -> LambdifiedModel:
    return lambdify_model(derive())


@settings(max_examples=25)
@given(robot=robots(), theta=angles_rad)
def test_matrices_match(
    by_wheels: dict[int, LambdifiedModel], robot: RobotParams, theta: float
) -> None:
    errors = compare_matrices(by_wheels[robot.n_wheels], robot, theta)
    assert set(errors) >= {"(1) H", "(3) B_k", "(4) R", "(5) T", "(9) A_w", "(9) B_w"}
    worst = max(errors, key=errors.__getitem__)
    assert errors[worst] <= TOLERANCE, (worst, errors[worst])


@settings(max_examples=15)
@given(
    robot=robots(),
    theta=angles_rad,
    velocity=vectors3,
    voltages=st.lists(st.floats(-24.0, 24.0), min_size=5, max_size=5),
)
def test_jacobian_matches_finite_differences(
    by_wheels: dict[int, LambdifiedModel],
    robot: RobotParams,
    theta: float,
    velocity: np.ndarray,
    voltages: list[float],
) -> None:
    pose = np.array([0.3, -0.2, theta])
    errors = compare_jacobian(
        by_wheels[robot.n_wheels], robot, pose, velocity, np.array(voltages[: robot.n_wheels])
    )
    for key, value in errors.items():
        assert value <= FD_TOLERANCE, (key, value)


@settings(max_examples=20)
@given(robot=robots(wheels=3), theta=angles_rad)
def test_paper_closed_forms_match_coefficients(
    paper: LambdifiedModel, robot: RobotParams, theta: float
) -> None:
    robot = dataclasses.replace(robot, wheel_angles=(0.0, 2 * math.pi / 3, 4 * math.pi / 3))
    assert compare_coefficients(paper, robot) <= TOLERANCE
    assert max(compare_matrices(paper, robot, theta).values()) <= TOLERANCE


def test_rotated_layout_closed_forms_match_coefficients() -> None:
    rotated = lambdify_model(derive(wheel_angles=(sp.pi / 6, 5 * sp.pi / 6, 3 * sp.pi / 2)))
    robot = dataclasses.replace(
        RobotParams.default(), wheel_angles=(math.pi / 6, 5 * math.pi / 6, 3 * math.pi / 2)
    )
    assert compare_coefficients(rotated, robot) <= TOLERANCE


def test_closed_form_inverse_matches_input_allocation(paper: LambdifiedModel) -> None:
    """B_w^{-1} closed form (eq. (35)) against model.input_allocation."""
    closed = paper.source.closed
    s = paper.source.symbols
    inverse = sp.lambdify([list(s.parameters), s.theta], closed.substitute(closed.B_w_inverse))
    robot = RobotParams.default()
    values, _ = paper.arguments(robot)
    for theta in np.linspace(-3.0, 3.0, 7):
        got = inverse(values, theta)
        assert relative_error(got, numeric.input_allocation(robot, theta)) <= TOLERANCE


def test_a_wrong_numeric_model_is_caught(
    paper: LambdifiedModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The comparison can fail: a numeric B_w with the sign of row theta flipped."""
    original = numeric.dynamics_matrices

    def wrong(params: RobotParams, theta: float) -> tuple[np.ndarray, np.ndarray]:
        damping, input_matrix = original(params, theta)
        return damping, input_matrix * np.array([1.0, 1.0, -1.0])[:, None]

    monkeypatch.setattr(numeric, "dynamics_matrices", wrong)
    errors = compare_matrices(paper, RobotParams.default(), 0.4)
    assert errors["(9) B_w"] > 0.1
    assert errors["(9) A_w"] <= TOLERANCE


def test_layout_mismatch_is_an_error(paper: LambdifiedModel) -> None:
    robot = dataclasses.replace(RobotParams.default(), wheel_angles=(0.0, 2.0, 4.0))
    with pytest.raises(NotApplicableError, match="differ from the symbolic model"):
        compare_matrices(paper, robot, 0.0)
    four = dataclasses.replace(RobotParams.default(), wheel_angles=(0.0, 1.5, 3.0, 4.5))
    with pytest.raises(ShapeError, match="4 wheels but the symbolic model has 3"):
        compare_matrices(paper, four, 0.0)
    with pytest.raises(NotApplicableError, match="closed forms"):
        compare_coefficients(
            lambdify_model(derive(wheel_angles=(0, sp.pi / 2, sp.pi, 3 * sp.pi / 2))), four
        )


def test_relative_error() -> None:
    assert relative_error([1.0, 2.0], [1.0, 2.0]) == 0.0
    assert relative_error([1.0, 2.5], [1.0, 2.0]) == pytest.approx(0.25)
    assert relative_error([0.1], [0.0]) == pytest.approx(0.1)
    with pytest.raises(ShapeError, match="shapes differ"):
        relative_error([1.0], [1.0, 2.0])
