"""The back-to-back voltage limit derived from the rounding of the law.

Oracle: the Python controller (double) on the inputs the C sees. A 4-wheel robot at
45, 135, 225 and 315 deg (its PID's terms of a few hundred volts cancel to a few) had its
correct float PID export 1.04e-5 ``V_max`` off, above the former fixed limit of 1e-5:
``omni-toolbox design`` exited 1 for it. The derived limit passes it and still fails a
sign error and a constant off by one part in 10^4.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Literal

import numpy as np
import pytest

from omni_toolbox.codegen.backtoback import back_to_back, random_inputs, voltage_rounding_bound
from omni_toolbox.codegen.checks import Check
from omni_toolbox.codegen.export import export_controller
from omni_toolbox.codegen.harness import compile_controller
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

FOUR = dataclasses.replace(
    RobotParams.default(), wheel_angles=tuple(math.pi / 4 * k for k in (1, 3, 5, 7))
)
GAINS = Gains.default(robot=FOUR)


Real = Literal["double", "float"]


def _checks(tmp_path: Path, real: Real, edit: tuple[str, str] | None = None) -> list[Check]:
    result = export_controller(FOUR, GAINS, tmp_path / "export", kind="pid", real=real)
    if edit is not None:
        text = result.source.read_text()
        assert text.count(edit[0]) == 1, edit[0]
        result.source.write_text(text.replace(*edit))
    return back_to_back(compile_controller(result, tmp_path / "build"), 10_000, 0)


def _failed(checks: list[Check]) -> list[str]:
    return [c.name for c in checks if c.limit is not None and not c.value <= c.limit]


@pytest.mark.parametrize("real", ["float", "double"])
def test_the_four_wheel_pid_export_passes(tmp_path: Path, real: Real) -> None:
    checks = _checks(tmp_path, real)
    assert not _failed(checks), [c.line() for c in checks]
    voltage, ratio = checks[0], checks[1]
    assert voltage.name == "b2b step voltage / V_max (10000 inputs)"
    assert ratio.name == "step voltage error / its rounding bound, worst input"
    # The error is the rounding's (not zero) and well within the bound of every input.
    assert voltage.limit is not None
    assert 0.0 < voltage.value <= voltage.limit and 0.0 < ratio.value < 0.5
    # The limit is the unit roundoff times the law's condition (here 1,000 to 10,000).
    eps = {"float": 2.0**-23, "double": 2.0**-52}[real]
    assert 1e3 * eps < voltage.limit < 1e4 * eps


@pytest.mark.parametrize(
    ("edit", "failing"),
    [
        # K_p = 300 of every axis, negated: a sign error.
        (("a16=300.f;", "a16=-300.f;"), "b2b step voltage / V_max (10000 inputs)"),
        # K_p 300 -> 300.03: within the worst input's bound, not within its own.
        (("a16=300.f;", "a16=300.03f;"), "step voltage error / its rounding bound, worst input"),
    ],
)
def test_a_wrong_float_export_fails(tmp_path: Path, edit: tuple[str, str], failing: str) -> None:
    checks = _checks(tmp_path, "float", edit)
    assert failing in _failed(checks), [c.line() for c in checks]


def test_the_bound_is_zero_free_and_scales_with_epsilon() -> None:
    inputs = random_inputs(200, 3, seed=4, turns=False)
    bound = voltage_rounding_bound("pid", FOUR, GAINS, inputs, 1e-7)
    assert bound.shape == (200, 4)
    # At least c eps V_max everywhere (the clamp's rounding), more where operands are large.
    assert np.all(bound >= 4.0 * 1e-7 * FOUR.voltage_limit)
    assert bound.max() > 10 * bound.min()
    np.testing.assert_allclose(
        voltage_rounding_bound("pid", FOUR, GAINS, inputs, 2e-7), 2.0 * bound, rtol=1e-12
    )
