"""Fixtures shared by the tests of ``tests/omni_toolbox``."""

from __future__ import annotations

from typing import Literal

import pytest

from omni_toolbox.codegen.fixed.checks.harness import compile_fixed
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams


@pytest.fixture(scope="module", params=["ismc", "pid"])
def exported(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """``(result, compiled)``: the fixed-point export of the default robot and gains, each law.

    The module's ``FIXED_PARAMETERS`` (``"baked"`` when absent, or ``"vector"``) is the
    export's ``parameters``; ``compiled`` is its C built on the host
    (:func:`~omni_toolbox.codegen.fixed.checks.harness.compile_fixed`).
    """
    parameters: Literal["baked", "vector"] = getattr(request.module, "FIXED_PARAMETERS", "baked")
    robot = RobotParams.default()
    directory = tmp_path_factory.mktemp(f"fixed-{parameters}-{request.param}")
    result = export_fixed(
        robot,
        Gains.default(robot=robot),
        directory / "export",
        kind=request.param,
        parameters=parameters,
    )
    compiled = compile_fixed(result.law, result.directory, result.api, build=directory)
    return result, compiled
