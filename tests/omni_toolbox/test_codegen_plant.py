"""The plant the export is checked against: the project's model, in the example and in the loop."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from omni_toolbox import model
from omni_toolbox.codegen import export_controller, verify_export
from omni_toolbox.codegen.plant import PLANT_STATE, plant_step_function
from omni_toolbox.conventions import STATE
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default()


def _numpy_rk4(robot: RobotParams, state: np.ndarray, voltage: np.ndarray, h: float) -> np.ndarray:
    """The independent oracle: classical RK4 on the NumPy model of eq. (9)."""
    k_1 = model.state_derivative(robot, state, voltage)
    k_2 = model.state_derivative(robot, state + 0.5 * h * k_1, voltage)
    k_3 = model.state_derivative(robot, state + 0.5 * h * k_2, voltage)
    k_4 = model.state_derivative(robot, state + h * k_3, voltage)
    return state + (h / 6.0) * (k_1 + 2.0 * k_2 + 2.0 * k_3 + k_4)


@pytest.mark.parametrize("angles", [ROBOT.wheel_angles, (0.0, 1.4, math.pi, 4.6)])
def test_plant_step_is_rk4_of_the_numpy_model(angles: tuple[float, ...]) -> None:
    robot = RobotParams(**{**ROBOT.to_dict(), "wheel_angles": angles})
    step = plant_step_function(robot, 1e-3)
    rng = np.random.default_rng(4)
    for _ in range(20):
        state = rng.normal(size=6)
        voltage = rng.uniform(-20, 20, robot.n_wheels)  # inside the drive's limit
        got = np.asarray(step(state, voltage)).ravel()
        np.testing.assert_allclose(got, _numpy_rk4(robot, state, voltage, 1e-3), rtol=1e-12)
    assert PLANT_STATE.elements == STATE  # the order of the NumPy model's state


def test_example_integrates_the_generated_plant(tmp_path: Path) -> None:
    """No hand-written plant or integrator in example/main.c: CasADi's code does the step."""
    result = export_controller(ROBOT, GAINS, tmp_path)
    text = (tmp_path / "example" / "main.c").read_text()
    assert "casadi.CodeGenerator output for omni_toolbox.codegen.plant" in text
    assert "begin CasADi" in text
    assert "omni_ismc_example_plant:(x[6],voltage[3])->(x_next[6])" in text
    assert not re.search(r"\brk4\b|MASS|INERTIA", text)
    assert result.files[-1].name == "main.c"


def test_software_in_the_loop_fails_for_a_wrong_constant(tmp_path: Path) -> None:
    """The in-the-loop check can fail: K_d of 20 changed to 21 in the generated C."""
    result = export_controller(ROBOT, GAINS, tmp_path)
    text = result.source.read_text()
    assert text.count("=20.;") >= 1
    result.source.write_text(text.replace("=20.;", "=21.;"))
    report = verify_export(result, samples=10, scenarios=("line",), make=False)
    sil = next(c for c in report.checks if c.name.startswith("SIL line: |e_C"))
    assert not sil.passed, report.format()


def test_software_in_the_loop_follows_a_slower_sample_time(tmp_path: Path) -> None:
    slow = dataclasses.replace(GAINS, sample_time=2e-3)
    result = export_controller(ROBOT, slow, tmp_path)
    report = verify_export(result, samples=10, scenarios=("circle",), make=False)
    assert report.passed, report.format()
    assert report.value("SIL circle: |e_C - e_simulator| (position)") <= 1e-9
