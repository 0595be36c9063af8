"""Text, LaTeX and Markdown output: every equation appears under its number."""

from __future__ import annotations

import pytest

from derivation.ismc import derive_ismc
from derivation.model import derive
from derivation.render import latex_document, markdown_document, text


@pytest.fixture(scope="module")
def parts():  # type: ignore[no-untyped-def]
    return derive(), derive_ismc()


NUMBERS = (*range(1, 10), 18, 21, 22, 23, 24, 42, 47, 48, 49, 50, 52)


def test_text_numbers_every_equation(parts) -> None:  # type: ignore[no-untyped-def]
    output = text(*parts)
    for number in NUMBERS:
        assert f"\n({number}) " in output, number
    assert "a_1 = -3*K_b*K_t*n**2/(2*M_t*R_a*R_w**2)" in output
    assert "det B_w = 3*sqrt(3)*K_t**3*L*n**3/(2*I_z*M_t**2*R_a**3*R_w**3)" in output


def test_latex_tags_every_equation(parts) -> None:  # type: ignore[no-untyped-def]
    output = latex_document(*parts)
    assert output.count(r"\begin{equation}") == output.count(r"\end{equation}") == len(NUMBERS)
    for number in NUMBERS:
        assert rf"\tag{{{number}}}\label{{eq:{number}}}" in output
    assert r"\ddot{x}" in output and r"\dot{\theta}" in output
    assert output.startswith("% Generated") and output.rstrip().endswith(r"\end{document}")


def test_markdown_tags_every_equation(parts) -> None:  # type: ignore[no-untyped-def]
    output = markdown_document(*parts)
    for number in NUMBERS:
        assert f"**({number})**" in output and rf"\tag{{{number}}}" in output
    assert output.count("$$") % 2 == 0


def test_four_wheels_have_no_closed_forms() -> None:
    import sympy as sp

    output = text(derive(wheel_angles=(0, sp.pi / 2, sp.pi, 3 * sp.pi / 2)), derive_ismc())
    assert "closed forms" not in output
    assert "(9) the robot model" in output
