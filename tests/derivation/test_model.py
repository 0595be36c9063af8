"""The paper's route, derivation.model, against the printed equations (docs/paper_equations.md)."""

from __future__ import annotations

import dataclasses
import math

import pytest
import sympy as sp

from derivation._algebra import matrix_vanishes
from derivation.model import (
    PAPER_WHEEL_ANGLES,
    angles_from_degrees,
    derive,
    has_symmetric_layout_exact,
)
from derivation.proofs import applicable_proofs, prove_paper_printed_forms
from omni_toolbox.exceptions import ParameterError, ParameterTypeError
from omni_toolbox.model import has_symmetric_layout
from omni_toolbox.params import RobotParams


@pytest.fixture(scope="module")
def paper():  # type: ignore[no-untyped-def]
    return derive()


@pytest.fixture(scope="module")
def square():  # type: ignore[no-untyped-def]
    return derive(wheel_angles=(0, sp.pi / 2, sp.pi, 3 * sp.pi / 2))


def test_equations_are_keyed_by_paper_number(paper) -> None:  # type: ignore[no-untyped-def]
    assert list(paper.equations) == list(range(1, 10))
    for number, equation in paper.equations.items():
        assert equation.number == number
        assert equation.tag == f"({number})"
        assert isinstance(equation.relation, sp.Eq)


def test_record_is_frozen(paper) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.A_w = sp.eye(3)
    with pytest.raises(TypeError):
        paper.equations[1] = None


def test_paper_matrices_as_printed(paper) -> None:  # type: ignore[no-untyped-def]
    """A_w, B_w and T of equations.md, typed in independently, with n and K_b generalised."""
    s = paper.symbols
    c, si, r3 = sp.cos(s.theta), sp.sin(s.theta), sp.sqrt(3)
    a1 = -3 * s.n**2 * s.K_t * s.K_b / (2 * s.R_w**2 * s.M_t * s.R_a)
    a2 = -3 * s.n**2 * s.K_t * s.K_b * s.L**2 / (s.R_w**2 * s.I_z * s.R_a)
    b1 = s.n * s.K_t / (2 * s.R_w * s.M_t * s.R_a)
    b2 = s.n * s.K_t * s.L / (s.R_w * s.I_z * s.R_a)
    B_w = sp.Matrix(
        [
            [2 * b1 * c, -b1 * c - r3 * b1 * si, -b1 * c + r3 * b1 * si],
            [2 * b1 * si, -b1 * si + r3 * b1 * c, -b1 * si - r3 * b1 * c],
            [b2, b2, b2],
        ]
    )
    T = sp.Matrix([[2 * c, -c - r3 * si, -c + r3 * si], [2 * si, -si + r3 * c, -si - r3 * c]])
    T = T.col_join(sp.Matrix([[1 / s.L] * 3])) / 3
    assert (paper.A_w - sp.diag(a1, a1, a2)).is_zero_matrix
    assert matrix_vanishes(paper.B_w - B_w) == []
    assert matrix_vanishes(paper.T - T) == []
    assert paper.B_k == sp.Matrix(
        [[1, -sp.Rational(1, 2), -sp.Rational(1, 2)], [0, r3 / 2, -r3 / 2], [s.L] * 3]
    )


def test_paper_with_n_1_and_k_b_k_t_is_the_paper(paper) -> None:  # type: ignore[no-untyped-def]
    s = paper.symbols
    direct = {s.n: 1, s.K_b: s.K_t}
    a1 = paper.A_w[0, 0].subs(direct)
    assert sp.simplify(a1 + 3 * s.K_t**2 / (2 * s.R_w**2 * s.M_t * s.R_a)) == 0
    det = paper.closed.det_B_w.subs(direct)
    assert det == 3 * sp.sqrt(3) * s.K_t**3 * s.L / (2 * s.I_z * s.M_t**2 * s.R_a**3 * s.R_w**3)


def test_motor_equations(paper) -> None:  # type: ignore[no-untyped-def]
    s = paper.symbols
    eq8 = paper.equations[8].rhs
    assert sp.expand(eq8.coeff(s.voltage) - s.n * s.K_t / (s.R_w * s.R_a)) == 0
    expected = -(s.n**2) * s.K_t * s.K_b / (s.R_w * s.R_a)
    assert sp.expand(eq8.coeff(s.wheel_speed) - expected) == 0
    assert paper.force_gain == s.n * s.K_t / (s.R_w * s.R_a)
    assert sp.simplify(paper.damping_gain - s.n**2 * s.K_t * s.K_b / (s.R_a * s.R_w**2)) == 0


def test_closed_forms_exist_only_for_three_wheels_120_deg_apart(paper, square) -> None:  # type: ignore[no-untyped-def]
    assert paper.closed is not None and paper.is_paper_layout
    rotated = derive(wheel_angles=(sp.pi / 6, 5 * sp.pi / 6, 3 * sp.pi / 2))
    assert rotated.closed is not None and not rotated.is_paper_layout
    assert square.closed is None
    # Clockwise order is symmetric too (the numeric predicate says so); det B_w changes sign.
    clockwise = derive(wheel_angles=(0, 4 * sp.pi / 3, 2 * sp.pi / 3))
    assert clockwise.closed is not None and clockwise.closed.det_B_w.is_negative
    assert paper.closed.det_B_w.is_positive
    for proof in applicable_proofs(clockwise):
        if proof.function is not prove_paper_printed_forms:
            proof.function(clockwise)


@pytest.mark.parametrize(
    "degrees",
    [
        "0,120,240",
        "0,240,120",
        "30,150,270",
        "-90,30,150",
        "10,130,610",
        "0,90,180,270",
        "0,10,20",
        "0,120,241",
        "0,119.999,240",
        "60,180,300,90",
    ],
)
def test_exact_and_numeric_symmetry_predicates_agree(degrees: str) -> None:
    angles = angles_from_degrees(degrees)
    numeric = RobotParams(
        **{**RobotParams.default().to_dict(), "wheel_angles": [float(a) for a in angles]}
    )
    assert has_symmetric_layout_exact(angles) == has_symmetric_layout(numeric)
    assert has_symmetric_layout_exact(angles) == (derive(wheel_angles=angles).closed is not None)


def test_four_wheel_layout_has_constant_damping(square) -> None:  # type: ignore[no-untyped-def]
    """Four wheels 90 deg apart: B_k B_k^T = diag(2, 2, 4 L^2), so A_w = -g H diag(2, 2, 4 L^2)."""
    s = square.symbols
    gain = s.n**2 * s.K_t * s.K_b / (s.R_a * s.R_w**2)
    expected = -gain * sp.diag(2 / s.M_t, 2 / s.M_t, 4 * s.L**2 / s.I_z)
    assert matrix_vanishes(square.A_w - expected) == []
    assert square.T.shape == (3, 4) and square.B_w.shape == (3, 4)


def test_float_angles_become_exact() -> None:
    model = derive(wheel_angles=(0.0, 2 * math.pi / 3, 4 * math.pi / 3))
    assert model.wheel_angles == PAPER_WHEEL_ANGLES
    assert model.is_paper_layout


def test_symbolic_angles() -> None:
    d = sp.symbols("d_1:4", real=True)
    model = derive(wheel_angles=d)
    paper_values = dict(zip(d, PAPER_WHEEL_ANGLES, strict=True))
    assert matrix_vanishes(model.B_w.subs(paper_values) - derive().B_w) == []


@pytest.mark.parametrize(
    ("angles", "error", "message"),
    [
        ((0, sp.pi), ParameterError, "at least 3 wheels"),
        ((0, sp.pi, 0), ParameterError, "rank-deficient"),
        ("0,1,2", ParameterTypeError, "sequence of angles"),
        ((0, "a", 1), ParameterTypeError, r"wheel_angles\[1\]"),
        ((0, math.nan, 1), ParameterError, "finite"),
    ],
)
def test_bad_layouts(angles: object, error: type[Exception], message: str) -> None:
    with pytest.raises(error, match=message):
        derive(wheel_angles=angles)  # type: ignore[arg-type]


def test_angles_from_degrees() -> None:
    assert angles_from_degrees("0, 120,240") == PAPER_WHEEL_ANGLES
    assert angles_from_degrees("22.5,45")[0] == sp.pi / 8
    with pytest.raises(ParameterError, match="wheel angle 2 'ninety'"):
        angles_from_degrees("0,ninety,180")
    with pytest.raises(ParameterError, match="wheel angle 3 ''"):
        angles_from_degrees("0,90,")
