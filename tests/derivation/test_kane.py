"""The second route (Kane's method) agrees with the paper's route for 3 and 4 wheels."""

from __future__ import annotations

import dataclasses

import pytest
import sympy as sp

from derivation.kane import derive_kane
from derivation.model import derive
from derivation.proofs import ProofError, prove_routes_agree
from omni_toolbox.exceptions import ShapeError

LAYOUTS = {
    "paper": (0, 2 * sp.pi / 3, 4 * sp.pi / 3),
    "square": (0, sp.pi / 2, sp.pi, 3 * sp.pi / 2),
    "diagonal": (sp.pi / 4, 3 * sp.pi / 4, 5 * sp.pi / 4, 7 * sp.pi / 4),
    "uneven": (0, sp.pi / 3, sp.pi, 4 * sp.pi / 3),
    "irregular": (sp.Rational(1, 10), 2, 4),
}


@pytest.mark.parametrize("name", LAYOUTS)
def test_routes_agree(name: str) -> None:
    model = derive(wheel_angles=LAYOUTS[name])
    assert prove_routes_agree(model) is None


def test_kane_mass_matrix_and_rim_speed_for_wheel_one() -> None:
    """Wheel 1 of the paper drives along body x at arm L: rim speed = c x' + s y' + L theta'."""
    model = derive()
    s = model.symbols
    kane = derive_kane(wheel_angles=model.wheel_angles, symbols=s)
    assert kane.mass_matrix == sp.diag(s.M_t, s.M_t, s.I_z)
    x_dot, y_dot, theta_dot = s.velocity
    expected = sp.cos(s.theta) * x_dot + sp.sin(s.theta) * y_dot + s.L * theta_dot
    assert sp.expand(kane.rim_speeds[0] - expected) == 0


def test_disagreement_is_detected_and_names_the_equation() -> None:
    model = derive()
    wrong = dataclasses.replace(model, B_w=sp.ImmutableMatrix(model.B_w * 2))
    with pytest.raises(ProofError, match=r"^\(9\) Kane") as caught:
        prove_routes_agree(wrong)
    assert caught.value.equation == 9
    flipped = dataclasses.replace(model, B_k=sp.ImmutableMatrix(-model.B_k))
    with pytest.raises(ProofError, match=r"^\(4\)"):
        prove_routes_agree(flipped)


def test_symbol_count_must_match() -> None:
    model = derive()
    with pytest.raises(ShapeError, match="4 angles but symbols are for 3 wheels"):
        derive_kane(wheel_angles=(0, 1, 2, 3), symbols=model.symbols)
