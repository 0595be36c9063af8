"""The symbolic proofs pass on the derived model and fail, naming the equation, on a wrong one."""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

import pytest
import sympy as sp

from derivation import proofs
from derivation.model import Equation, derive
from omni_toolbox.exceptions import NotApplicableError, OmniToolboxError

Matrix = sp.ImmutableMatrix


@pytest.fixture(scope="module")
def paper():  # type: ignore[no-untyped-def]
    return derive()


@pytest.fixture(scope="module")
def diagonal():  # type: ignore[no-untyped-def]
    return derive(wheel_angles=(sp.pi / 4, 3 * sp.pi / 4, 5 * sp.pi / 4, 7 * sp.pi / 4))


def test_every_proof_passes_on_the_paper(paper) -> None:  # type: ignore[no-untyped-def]
    applicable = proofs.applicable_proofs(paper)
    assert [p.name for p in applicable] == [p.name for p in proofs.PROOFS]
    for proof in applicable:
        assert proof.function(paper) is None


def test_four_wheel_proofs(diagonal) -> None:  # type: ignore[no-untyped-def]
    names = {p.name for p in proofs.applicable_proofs(diagonal)}
    assert names == {
        "routes_agree",
        "wheel_geometry",
        "rotation",
        "kinematics_inverse",
        "motor_law",
        "matrix_formulas",
        "wheel_gram",
        "constant_damping",
    }
    for proof in proofs.applicable_proofs(diagonal):
        proof.function(diagonal)


def test_uneven_layout_has_no_scalar_gram() -> None:
    model = derive(wheel_angles=(0, sp.pi / 3, sp.pi, 4 * sp.pi / 3))
    assert not proofs.has_scalar_gram(model)
    with pytest.raises(proofs.ProofError, match=r"^\(9\) B_k B_k\^T = diag\(4/2, 4/2, 4 L\^2\)"):
        proofs.prove_wheel_gram(model)


def test_paper_only_proofs_refuse_other_layouts(diagonal) -> None:  # type: ignore[no-untyped-def]
    for proof in (
        proofs.prove_det_B_w,
        proofs.prove_B_w_inverse,
        proofs.prove_closed_forms,
        proofs.prove_paper_printed_forms,
    ):
        with pytest.raises(NotApplicableError, match="wheel_angles"):
            proof(diagonal)


def _with(model, **changes):  # type: ignore[no-untyped-def]
    return dataclasses.replace(model, **changes)


def test_wrong_kinematics_fails(paper) -> None:  # type: ignore[no-untyped-def]
    wrong = _with(paper, T=Matrix(paper.T.T.T * 2))
    with pytest.raises(proofs.ProofError, match=r"^\(5\) T\(theta\) \(R B_k\)\^T = I") as caught:
        proofs.prove_kinematics_inverse(wrong)
    assert caught.value.equation == 5
    assert isinstance(caught.value, AssertionError)
    assert caught.value.residual != 0


def test_wrong_rotation_fails(paper) -> None:  # type: ignore[no-untyped-def]
    theta = paper.symbols.theta
    wrong = _with(paper, R=Matrix(paper.R.subs(sp.sin(theta), 2 * sp.sin(theta))))
    with pytest.raises(proofs.ProofError, match=r"^\(4\) R R\^T = I"):
        proofs.prove_rotation(wrong)


def test_wrong_det_fails(paper) -> None:  # type: ignore[no-untyped-def]
    closed = dataclasses.replace(paper.closed, det_B_w=paper.closed.det_B_w * 2)
    with pytest.raises(proofs.ProofError, match=r"^\(9\) det B_w"):
        proofs.prove_det_B_w(_with(paper, closed=closed))


def test_wrong_inverse_fails(paper) -> None:  # type: ignore[no-untyped-def]
    inverse = paper.closed.B_w_inverse
    swapped = Matrix([inverse.row(1), inverse.row(0), inverse.row(2)])
    closed = dataclasses.replace(paper.closed, B_w_inverse=swapped)
    with pytest.raises(proofs.ProofError, match=r"B_w B_w\^\{-1\} = I"):
        proofs.prove_B_w_inverse(_with(paper, closed=closed))


def test_wrong_damping_fails(paper) -> None:  # type: ignore[no-untyped-def]
    wrong = _with(paper, A_w=Matrix(paper.A_w + sp.diag(0, 0, paper.symbols.theta)))
    with pytest.raises(proofs.ProofError, match=r"dA_w/dtheta = 0"):
        proofs.prove_constant_damping(wrong)
    with pytest.raises(proofs.ProofError, match=r"A_w = -\(n\^2"):
        proofs.prove_matrix_formulas(wrong)


def test_wrong_motor_law_fails(paper) -> None:  # type: ignore[no-untyped-def]
    s = paper.symbols
    eq7 = paper.equations[7]
    no_gear = Equation(7, eq7.title, eq7.lhs, s.motor_torque / s.R_w, s.motor_torque / s.R_w)
    equations = MappingProxyType({**paper.equations, 7: no_gear})
    with pytest.raises(proofs.ProofError, match=r"^\(7\) f R_w omega = tau_m omega_m"):
        proofs.prove_motor_law(_with(paper, equations=equations))


def test_wrong_printed_form_fails(paper) -> None:  # type: ignore[no-untyped-def]
    wrong = _with(paper, B_k=Matrix(paper.B_k.subs(paper.symbols.L, 2 * paper.symbols.L)))
    with pytest.raises(proofs.ProofError, match=r"^\(3\) B_k as printed"):
        proofs.prove_paper_printed_forms(wrong)


def test_proof_error_is_an_assertion_and_a_toolbox_error() -> None:
    import derivation

    assert derivation.ProofError is proofs.ProofError
    error = proofs.ProofError(9, "det B_w != 0", sp.Integer(0))
    assert isinstance(error, AssertionError) and isinstance(error, OmniToolboxError)
    assert str(error) == "(9) det B_w != 0 fails: residual 0"
