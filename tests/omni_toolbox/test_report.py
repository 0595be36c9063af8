"""The design report's arithmetic: the share of ISMC's advantage due to its equivalent gains,
what counts as no difference, and the derivation table."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from derivation.checks import CheckReport, CheckResult
from omni_toolbox.app.comparison import compare, pose_resolution
from omni_toolbox.app.report import advantage_from_gains
from omni_toolbox.app.report_sections import (
    axis_certificates,
    certificate_lines,
    certificate_table,
    derivation_section,
)
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.params import RobotParams


def test_share_when_equivalent_pid_matches_ismc() -> None:
    values = {"pid": (2.0, 1.0, 4.0), "ismc": (1.0, 0.5, 2.0), "pid_equivalent": (1.0, 0.75, 3.0)}
    assert advantage_from_gains(values, 0) == pytest.approx(1.0)
    assert advantage_from_gains(values, 1) == pytest.approx(0.5)
    assert advantage_from_gains(values, 2) == pytest.approx(0.5)


def test_share_above_one_when_equivalent_pid_beats_ismc() -> None:
    values = {"pid": (2.0,), "ismc": (1.0,), "pid_equivalent": (0.5,)}
    assert advantage_from_gains(values, 0) == pytest.approx(1.5)


def test_no_share_when_ismc_is_not_better() -> None:
    values = {"pid": (1.0,), "ismc": (1.2,), "pid_equivalent": (0.5,)}
    assert advantage_from_gains(values, 0) is None
    assert (
        advantage_from_gains({"pid": (1.0,), "ismc": (1.0,), "pid_equivalent": (0.0,)}, 0) is None
    )


def test_no_share_for_runs_that_never_settle_or_tiny_gains() -> None:
    inf = float("inf")
    assert (
        advantage_from_gains({"pid": (inf,), "ismc": (0.5,), "pid_equivalent": (0.4,)}, 0) is None
    )
    # A 2 % improvement is below the materiality threshold (5 %).
    assert (
        advantage_from_gains({"pid": (1.0,), "ismc": (0.98,), "pid_equivalent": (0.5,)}, 0) is None
    )
    # Both at the integration floor: no share.
    tiny = {"pid": (4e-12,), "ismc": (7e-14,), "pid_equivalent": (1e-13,)}
    assert advantage_from_gains(tiny, 0) is None


# The cells the report used to print as shares: each is now said in words.
def _cell(pid: float, ismc: float, equivalent: float, resolution: float = 1e-6):  # type: ignore[no-untyped-def]
    values = {"pid": (pid,), "ismc": (ismc,), "pid_equivalent": (equivalent,)}
    return compare(values, 0, resolution=resolution)


def test_a_negative_share_is_said_as_none() -> None:
    # circle, perturbed, IAE theta: ISMC 5.7 % better, the equivalent PID worse than the PID.
    cell = _cell(0.07087, 0.0668, 0.0747)
    assert cell.kind == "none"
    assert cell.share == pytest.approx((0.07087 - 0.0747) / (0.07087 - 0.0668))  # -0.94
    assert "%" not in cell.text("rad s") and "not better than the tuned PID" in cell.text("rad s")


def test_a_share_above_one_is_said_as_beating_ismc() -> None:
    # circle, nominal, settling time y: 246 % before.
    cell = _cell(0.926, 0.701, 0.373, resolution=1e-3)
    assert cell.kind == "beyond" and cell.share == pytest.approx(0.553 / 0.225)
    assert "%" not in cell.text("s") and "equivalent beats ISMC" in cell.text("s")


def test_differences_below_the_resolution_are_no_difference() -> None:
    # 1e-8 m against 1e-11 m: far below one encoder count, not "100 %".
    cell = _cell(7.879e-9, 6.619e-12, 3.858e-12, resolution=6.3e-5)
    assert cell.kind == "below_resolution" and cell.share is None
    assert cell.text("m").startswith("no difference")
    # An equivalent PID within the resolution of the ISMC gets all of the improvement.
    assert _cell(6.1e-4, 6.0e-5, 6.0e-5 + 1e-6, resolution=6.3e-5).kind == "all"


def test_a_share_between_none_and_all_is_a_percentage() -> None:
    cell = _cell(2.0, 1.0, 1.25)
    assert cell.kind == "part" and cell.share == pytest.approx(0.75)
    assert cell.text("m") == "75 %"
    assert _cell(1.0, 0.98, 0.5).kind == "not_better"  # 2 % < 5 %
    assert _cell(math.inf, 0.5, 0.4).kind == "not_finite"
    with pytest.raises(ParameterError, match="resolution must be > 0"):
        _cell(1.0, 0.5, 0.7, resolution=0.0)


def test_pose_resolution_is_one_count_through_eq_5() -> None:
    # T(0) = 1/3 [[2, -1, -1], [0, sqrt3, -sqrt3], [1/L, 1/L, 1/L]] for the paper's layout:
    # one count q = 2 pi R_w / (4 ppr) on wheel 1 moves x by 2q/3; on any wheel theta by q/(3L).
    robot = RobotParams.default()
    q = 2 * math.pi * robot.wheel_radius / (4 * robot.encoder_ppr)
    x, y, theta = pose_resolution(robot)
    assert x == pytest.approx(2 * q / 3, rel=1e-12) and y == x
    assert theta == pytest.approx(q / (3 * robot.body_radius), rel=1e-12)


def _report(checks: list[CheckResult]):  # type: ignore[no-untyped-def]
    report = CheckReport(wheel_angles=("0",), results=tuple(checks))
    return SimpleNamespace(
        derivation=report, derivation_checks=[(c.label, c.passed, c.detail) for c in checks]
    )


def test_one_derivation_row_per_equation_and_each_proof_once() -> None:
    checks = [
        CheckResult(1, "proof", "routes agree", True, ""),
        CheckResult(4, "proof", "routes agree", True, ""),
        CheckResult(4, "numeric", "R = omni_toolbox.model", True, "max rel. error 0"),
        CheckResult(9, "proof", "routes agree", True, ""),
        CheckResult(9, "proof", "det B_w > 0", False, "det is 0"),
    ]
    lines = derivation_section(_report(checks))  # type: ignore[arg-type]
    text = "\n".join(line for line in lines if line.startswith("|"))
    assert "FAILED: (9) proof: det B_w > 0" in lines[2]
    rows = [line for line in lines if line.startswith("| (")]
    assert [row.split(" | ")[0] for row in rows] == ["| (1)", "| (4)", "| (9)"]
    assert rows[1].endswith("| P1 | R: max rel. error 0 | ok |")
    assert rows[2].endswith("| P1, P2 | - | FAILED |")
    assert text.count("routes agree") == 1 and text.count("det B_w > 0") == 1
    assert "| P1 | routes agree | (1), (4), (9) | ok |" in text
    assert "| P2 | det B_w > 0 | (9) | FAILED |" in text


def _certified_result(certified: bool):  # type: ignore[no-untyped-def]
    from design.certificate import Certificate

    reason = (
        "certified (layer bound): |s| <= Phi and |e| within the error bound ...; worst wheel "
        "19.4 V of 24 V"
        if certified
        else "not certified: the drives saturate (wheel 2 needs 163.1 V of 24 V on circle at "
        "t = 0.068 s; axis x may ask 63.36 m/s^2, the drives give 10.25 m/s^2 at rest)"
    )
    certificate = Certificate(
        certified=certified,
        reason=reason,
        voltage_needed=(17.3, 19.4, 18.6) if certified else (161.2, 163.1, 162.0),
        voltage_limit=24.0,
        authority=(10.25, 10.25, 230.7),
        demand=(8.28, 9.66, 12.33) if certified else (63.36, 58.01, 122.4),
        saturating_wheels=() if certified else (1, 2, 3),
        limiting_axes=() if certified else ("x", "y"),
        scenarios=("line", "circle"),
    )
    design = SimpleNamespace(
        certificate=certificate,
        certified=certified,
        bound_method="layer",
        bound_used="layer",
        bound_reason="auto: the voltage bound does not certify",
        rejected=(("voltage", "not certified: the drives saturate (...)"),),
        initial_error=(0.1681, 0.1455, 0.1617),
    )
    cases = [
        SimpleNamespace(sensing="ideal", s_over_phi=(0.42, 0.3, 0.1)),
        SimpleNamespace(sensing="encoder", s_over_phi=(3.0, 3.0, 3.0)),  # not covered
    ]
    return SimpleNamespace(design=design, cases=cases)


def test_an_uncertified_report_opens_with_the_axes_and_why() -> None:
    result = _certified_result(False)
    opening = "\n".join(certificate_lines(result, where="opening"))  # type: ignore[arg-type]
    assert opening.startswith("**Not certified.** The drives saturate (wheel 2 needs 163.1 V")
    assert (
        "does not hold" not in opening
        and "hence the error bound of section 2, is not guaranteed on these axes" in opening
    )
    assert "worst case over every plant of the uncertainty box" in opening
    assert "error envelope" in opening and "max |s|/Phi <= 0.42, but that is measured" in opening
    assert "- x: beyond the drives: the law may ask 63.36 m/s^2, the drives give 10.25" in opening
    assert "- y: beyond the drives: the law may ask 58.01 m/s^2" in opening
    assert "- theta: within its authority" in opening and "wheel(s) 1, 2, 3 saturate" in opening
    assert [ok for _, ok, _ in axis_certificates(result)] == [False, False, False]  # type: ignore[arg-type]
    simulation = "\n".join(certificate_lines(result, where="simulation"))  # type: ignore[arg-type]
    assert simulation.startswith("Nothing here is certified")
    table = "\n".join(certificate_table(result))  # type: ignore[arg-type]
    assert "| wheel 2 | 163.1 V | 24 V | saturates |" in table
    assert "| x | 63.36 m/s^2 | 10.25 m/s^2 | not certified |" in table
    assert "Not used: voltage bound, not certified" in table


def test_a_certified_report_opens_with_what_is_certified_and_states_the_certificate() -> None:
    result = _certified_result(True)
    opening = certificate_lines(result, where="opening")  # type: ignore[arg-type]
    assert opening[0].startswith("**Certified.** ") and opening[1:] == [""]
    reason = result.design.certificate.reason  # type: ignore[attr-defined]
    claim = reason.split("): ", 1)[1]  # the claim first, then the bound and timing
    assert opening[0].startswith(f"**Certified.** {claim[0].upper()}{claim[1:]}")
    assert all(ok for _, ok, _ in axis_certificates(result))  # type: ignore[arg-type]
    simulation = "\n".join(certificate_lines(result, where="simulation"))  # type: ignore[arg-type]
    assert simulation.startswith("The certificate of section 2 holds (delta by the boundary-layer")
    advantage = "\n".join(certificate_lines(result, where="advantage"))  # type: ignore[arg-type]
    assert "certificate of section 2 on x, y, theta" in advantage
    table = "\n".join(certificate_table(result))  # type: ignore[arg-type]
    assert "| wheel 2 | 19.4 V | 24 V | ok |" in table
    assert "| theta | 12.33 rad/s^2 | 230.7 rad/s^2 | ok |" in table
