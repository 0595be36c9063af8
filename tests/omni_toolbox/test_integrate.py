"""The RK4 step against the exact response of linear systems (scipy.linalg.expm)."""

from __future__ import annotations

import itertools
import math

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm

from omni_toolbox.exceptions import ParameterError
from omni_toolbox.integrate import rk4_step

# A damped oscillator with a forcing input held over the step: x' = A x + b u.
A = np.array([[0.0, 1.0, 0.0], [-40.0, -3.0, 2.0], [0.0, 0.0, -5.0]])
B = np.array([0.0, 1.5, 1.0])
U = 0.7
X0 = np.array([0.3, -1.0, 0.5])


def _exact(h: float) -> np.ndarray:
    """ZOH response: the augmented matrix [[A, b u], [0, 0]] exponentiated."""
    augmented = np.zeros((4, 4))
    augmented[:3, :3], augmented[:3, 3] = A, B * U
    return (expm(augmented * h) @ np.append(X0, 1.0))[:3]


def _rk4(h: float, substeps: int = 1) -> np.ndarray:
    return rk4_step(lambda x, t: A @ x + B * U, X0, 0.0, h, substeps=substeps)


def test_local_error_is_fifth_order() -> None:
    errors = [np.abs(_rk4(h) - _exact(h)).max() for h in (0.02, 0.01, 0.005)]
    # O(h^5): halving h divides the error by 2^5 = 32 (to within the h^6 term).
    for coarse, fine in itertools.pairwise(errors):
        assert 26 < coarse / fine < 38
    assert errors[-1] < 1e-9


def test_one_step_is_the_fourth_order_taylor_polynomial_of_expm() -> None:
    h = 0.05
    augmented = np.zeros((4, 4))
    augmented[:3, :3], augmented[:3, 3] = A, B * U
    taylor = sum(np.linalg.matrix_power(augmented * h, k) / math.factorial(k) for k in range(5))
    np.testing.assert_allclose(_rk4(h), (taylor @ np.append(X0, 1.0))[:3], rtol=1e-14, atol=1e-15)


def test_substeps_equal_repeated_steps_and_converge() -> None:
    h = 0.04
    repeated = X0
    for _ in range(4):
        repeated = rk4_step(lambda x, t: A @ x + B * U, repeated, 0.0, h / 4)
    np.testing.assert_allclose(_rk4(h, substeps=4), repeated, rtol=1e-14)
    # Global error O(h^4): four substeps are about 4^4 = 256 times more accurate.
    ratio = np.abs(_rk4(h) - _exact(h)).max() / np.abs(_rk4(h, 4) - _exact(h)).max()
    assert 150 < ratio < 400


def test_time_argument_of_each_stage() -> None:
    # x' = cos(t): the exact increment sin(t + h) - sin(t) is reached to O(h^5).
    t, h = 0.3, 0.1
    got = rk4_step(lambda x, time: np.cos(time), 0.0, t, h)
    assert got == pytest.approx(math.sin(t + h) - math.sin(t), abs=h**5 / 2880 * 1.01)


def test_casadi_expressions_give_the_same_numbers() -> None:
    x, h = ca.SX.sym("x", 3), ca.SX.sym("h")
    next_x = rk4_step(lambda s, t: ca.mtimes(ca.DM(A), s) + B * U, x, 0, h)
    step = ca.Function("step", [x, h], [next_x])
    np.testing.assert_allclose(np.asarray(step(X0, 0.02)).ravel(), _rk4(0.02), rtol=1e-15)


@pytest.mark.parametrize("substeps", [0, 1.5, True])
def test_bad_substeps(substeps: object) -> None:
    with pytest.raises(ParameterError, match="substeps must be a whole number >= 1"):
        rk4_step(lambda x, t: x, 1.0, 0.0, 0.1, substeps=substeps)  # type: ignore[arg-type]
