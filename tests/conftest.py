"""Shared test configuration: hypothesis profiles, robot strategies, a check for leftovers."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from omni_toolbox.params import PAPER_WHEEL_ANGLES, RobotParams

# CI gets more examples; a developer's run stays quick. Deadlines are off:
# these machines are noisy and speed is measured in benchmarks/, not here.
settings.register_profile("dev", max_examples=40, deadline=None)
settings.register_profile(
    "ci", max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def positive(low: float, high: float) -> st.SearchStrategy[float]:
    """Log-uniform-ish positive floats in [low, high]."""
    return st.floats(math.log(low), math.log(high)).map(math.exp)


@st.composite
def robots(draw: st.DrawFn, *, wheels: int | None = None) -> RobotParams:
    """Random physically plausible robots; paper layout, a rotated 3-wheel one, or 4-6 wheels."""
    n = wheels if wheels is not None else draw(st.sampled_from([3, 3, 4, 5]))
    if n == 3 and draw(st.booleans()):
        angles = PAPER_WHEEL_ANGLES
    else:
        offset = draw(st.floats(-math.pi, math.pi))
        jitter = draw(st.lists(st.floats(-0.3, 0.3), min_size=n, max_size=n))
        angles = tuple(offset + 2 * math.pi * k / n + j for k, j in enumerate(jitter))
    return RobotParams(
        mass=draw(positive(0.5, 100.0)),
        inertia=draw(positive(0.005, 10.0)),
        body_radius=draw(positive(0.05, 0.5)),
        wheel_radius=draw(positive(0.01, 0.2)),
        torque_constant=draw(positive(0.005, 0.5)),
        armature_resistance=draw(positive(0.1, 20.0)),
        gear_ratio=draw(positive(1.0, 100.0)),
        back_emf_constant=draw(positive(0.005, 0.5)),
        wheel_angles=angles,
    )


angles_rad = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False)
vectors3 = st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3).map(np.array)


# -- nothing left behind in the source tree -------------------------------------------------

REPO = Path(__file__).resolve().parents[1]
_TOOL_FOLDERS = frozenset(
    {
        ".git",
        "__pycache__",
        ".pytest_cache",
        ".hypothesis",
        ".mypy_cache",
        ".ruff_cache",
        ".ipynb_checkpoints",
    }
)
"""Folders of git, Python and the tools the suite runs: their contents are not the tests'."""
_BEFORE = pytest.StashKey[set[str]]()


def _tree_files(root: Path) -> set[str]:
    """Every file under ``root`` outside :data:`_TOOL_FOLDERS` and ``*.egg-info``, relative."""
    found: set[str] = set()
    for folder, subfolders, files in os.walk(root):
        subfolders[:] = [
            name
            for name in subfolders
            if name not in _TOOL_FOLDERS and not name.endswith(".egg-info")
        ]
        base = Path(folder).relative_to(root)
        found.update(str(base / name) for name in files)
    return found


def pytest_sessionstart(session: pytest.Session) -> None:
    session.config.stash[_BEFORE] = _tree_files(REPO)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    before = session.config.stash.get(_BEFORE, None)
    if before is None:
        return
    left = sorted(_tree_files(REPO) - before)
    if left:
        shown = ", ".join(left[:10]) + (f" and {len(left) - 10} more" if len(left) > 10 else "")
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            reporter.write_line(
                f"FAILED: the tests left files in the source tree: {shown}", red=True
            )
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


# -- nothing left behind in the temporary folder ---------------------------------------------
# pytest keeps the last runs' tmp_path folders under <tmp>/pytest-of-<user> by default, and
# the code under test (compilers, the live page's workers, exports, Chromium) makes its own
# temporary folders. The run gets one fresh folder instead: pytest's base temporary folder
# (xdist's workers get theirs under it) and TMPDIR for everything else, inherited by every
# process the tests start; it is removed when the run ends, so whatever a killed process
# left in it goes too. A --basetemp given on the command line is the user's and kept.
_OWN_ROOT = pytest.StashKey[Path]()


def pytest_configure(config: pytest.Config) -> None:
    if hasattr(config, "workerinput") or config.option.basetemp:
        return
    import tempfile

    root = Path(tempfile.mkdtemp(prefix="omni-toolbox-tests-"))
    # pytest empties its base folder when it first makes it: TMPDIR lives beside it.
    config.option.basetemp = str(root / "pytest")
    (root / "tmp").mkdir()
    os.environ["TMPDIR"] = str(root / "tmp")
    tempfile.tempdir = None  # gettempdir() reads TMPDIR again
    config.stash[_OWN_ROOT] = root


def pytest_unconfigure(config: pytest.Config) -> None:
    root = config.stash.get(_OWN_ROOT, None)
    if root is not None:
        import shutil

        shutil.rmtree(root, ignore_errors=True)
