"""The cases of the fixed-point sweep, read from ``tests/data/fixed_sweep.toml``.

The file (its comments state the fields) is data: the tests read it here and
``benchmarks/bench_fixed_sweep.py`` reads it too, so that neither imports the other.
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omni_toolbox.gains import Gains
from omni_toolbox.laws import LawKind
from omni_toolbox.params import RobotParams

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data" / "fixed_sweep.toml"
KINDS: tuple[LawKind, ...] = ("ismc", "pid")


@functools.cache
def _tuned(robot: RobotParams, sample_time: float, options: tuple[tuple[str, Any], ...]) -> Gains:
    from design.tune import tune

    design = tune(robot, sample_time=sample_time, allow_saturation=True, **dict(options))
    return design.gains


@dataclass(frozen=True)
class SweepCase:
    """One ``[[case]]`` of the file; ``gains()`` builds its gains (``tune`` takes a second)."""

    key: str
    name: str
    robot: RobotParams
    sample_time: float = 1e-3
    tune: tuple[tuple[str, Any], ...] | None = None
    pose_range: float | None = None

    def gains(self) -> Gains:
        """``Gains.default(T_s)``, or what ``tune --allow-saturation`` writes for ``tune``."""
        if self.tune is None:
            return Gains.default(self.sample_time, robot=self.robot)
        return _tuned(self.robot, self.sample_time, self.tune)


def _hashable(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def _case(table: dict[str, Any]) -> SweepCase:
    if "robot_file" in table:
        robot = RobotParams.from_toml(REPO / table["robot_file"])
    else:
        values = {**RobotParams.default().to_dict(), **table.get("robot", {})}
        robot = RobotParams.from_mapping(values, source=f"{DATA}: {table['key']}")
    tune = table.get("tune")
    return SweepCase(
        key=table["key"],
        name=table["name"],
        robot=robot,
        sample_time=table.get("sample_time", 1e-3),
        tune=None if tune is None else tuple((k, _hashable(v)) for k, v in sorted(tune.items())),
        pose_range=table.get("pose_range"),
    )


CASES: tuple[SweepCase, ...] = tuple(
    _case(table) for table in tomllib.loads(DATA.read_text())["case"]
)
BY_KEY = {case.key: case for case in CASES}
