"""Cost of the exported step on an emulated Cortex-M4F (exact instruction counts from QEMU).

Skipped, naming the Debian packages, where the cross tools are absent.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from omni_toolbox.codegen import export_controller
from omni_toolbox.firmware import run_pil, step_profile
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

from .test_firmware import TOOLS_MISSING

pytestmark = pytest.mark.skipif(TOOLS_MISSING is not None, reason=TOOLS_MISSING or "")

M4F_BUDGET = 300.0
"""Instructions per step, call site included, at ``-O2`` on a Cortex-M4F."""


@pytest.mark.slow
def test_cortex_m4f_float_ismc_step_within_300_instructions(tmp_path: Path) -> None:
    result = export_controller(RobotParams.default(), Gains.default(), tmp_path, real="float")
    (row,) = run_pil(result, ["cortex-m4f"], samples=16).results
    assert row.instructions_per_step <= M4F_BUDGET
    profile = step_profile(result, "cortex-m4f")
    # The step calls nothing (no C library sin/cos, no out-of-line helper) on the fast path.
    assert set(profile) == {f"{result.api}_step", "main"}
