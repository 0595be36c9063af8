"""run_checks: every equation (1)-(9) is checked, and a mismatch is reported against its number."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from derivation.checks import run_checks
from omni_toolbox import model as numeric


@pytest.fixture(scope="module")
def paper_report():  # type: ignore[no-untyped-def]
    return run_checks(samples=4)


def test_paper_report_covers_every_equation(paper_report) -> None:  # type: ignore[no-untyped-def]
    assert paper_report.passed
    assert set(range(1, 10)) <= set(paper_report.equations)
    assert {21, 22, 23, 24, 47, 49, 52} <= set(paper_report.equations)
    for number in range(1, 10):
        kinds = {r.kind for r in paper_report.for_equation(number)}
        assert "proof" in kinds, number
    numeric_equations = {r.equation for r in paper_report if r.kind == "numeric"}
    assert numeric_equations == {1, 3, 4, 5, 8, 9}
    assert paper_report.failed_equations == ()
    assert all(r.label.startswith(f"({r.equation}) ") for r in paper_report)
    assert len(paper_report) == len(paper_report.results)


def test_four_wheel_report_passes() -> None:
    report = run_checks(wheel_angles=(0, sp.pi / 2, sp.pi, 3 * sp.pi / 2), samples=2)
    assert report.passed
    assert set(range(1, 10)) <= set(report.equations)


def test_float_angles_from_a_robot_file() -> None:
    report = run_checks(wheel_angles=(0.0, 2 * np.pi / 3, 4 * np.pi / 3), samples=2)
    assert report.passed
    assert report.wheel_angles == ("0", "2*pi/3", "4*pi/3")


def test_irregular_float_layout() -> None:
    """Angles that are no multiple of pi stay exact rationals; numeric checks still match."""
    report = run_checks(wheel_angles=(0.1, 2.2, 4.0), samples=2)
    assert report.passed
    assert {r.equation for r in report if r.kind == "numeric"} == {1, 3, 4, 5, 8, 9}


def test_numeric_mismatch_names_the_equation(monkeypatch: pytest.MonkeyPatch) -> None:
    original = numeric.kinematics_matrix
    monkeypatch.setattr(
        numeric, "kinematics_matrix", lambda params, theta: original(params, theta) * 1.001
    )
    report = run_checks(samples=2)
    assert not report.passed
    assert report.failed_equations == (5,)
    (failure,) = [r for r in report if not r.passed]
    assert failure.kind == "numeric" and failure.name.startswith("T ")


@pytest.mark.parametrize("degrees", ["0,10,20", "0,1,2"])
def test_an_ill_conditioned_but_valid_layout_is_not_a_failed_derivation(degrees: str) -> None:
    from derivation.checks import MATRIX_TOLERANCE
    from derivation.model import angles_from_degrees
    from omni_toolbox.exceptions import LayoutWarning

    # Valid but ill-conditioned: the robots of the numeric checks draw the warning.
    with pytest.warns(LayoutWarning, match="ill-conditioned B_k"):
        report = run_checks(wheel_angles=angles_from_degrees(degrees), samples=4)
    assert report.passed, [r.detail for r in report if not r.passed]
    (kinematics,) = [r for r in report if r.kind == "numeric" and r.name.startswith("T ")]
    assert "scaled by cond(B_k B_k^T)" in kinematics.detail
    # The paper's layout keeps a tight tolerance: the scaling follows the conditioning.
    paper = [r for r in run_checks(samples=4) if r.kind == "numeric" and r.name.startswith("T ")]
    tolerance = float(paper[0].detail.split("(tol ")[1].split()[0])
    assert tolerance <= 10 * MATRIX_TOLERANCE
