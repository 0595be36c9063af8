"""Execute every committed notebook under notebooks/ in a fresh kernel; any error fails the test.

The notebooks hold no logic of their own (they call the packages), so this is
how the suite keeps them true. They must be committed with outputs cleared.
Only the notebooks git tracks run: copies an editor or ``jupyter nbconvert``
leaves beside them (``*.nbconvert.ipynb``, checkpoints) are not the project's.
Each kernel starts in a temporary working directory of its own.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import nbclient
import nbformat
import pytest

REPO = Path(__file__).resolve().parents[1]


def committed_notebooks() -> list[Path]:
    """The notebooks git tracks under notebooks/, sorted; empty outside a git checkout."""
    try:
        listed = subprocess.run(
            ["git", "ls-files", "-z", "--", "notebooks/*.ipynb"],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return []
    return sorted(REPO / name for name in listed.split("\0") if name)


NOTEBOOKS = committed_notebooks()


def test_the_notebooks_are_found() -> None:
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout: the committed notebooks cannot be listed")
    names = [path.name for path in NOTEBOOKS]
    assert "04_design_walkthrough.ipynb" in names
    assert not [name for name in names if name.endswith(".nbconvert.ipynb")]


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path: Path, tmp_path: Path) -> None:
    notebook = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        notebook,
        timeout=600,
        kernel_name="python3",
        resources={"metadata": {"path": str(tmp_path)}},
    )
    client.execute()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_committed_without_outputs(path: Path) -> None:
    notebook = nbformat.read(path, as_version=4)
    for cell in notebook.cells:
        if cell.cell_type == "code":
            assert not cell.outputs, f"{path.name}: clear the outputs before committing"
            assert cell.execution_count is None, f"{path.name}: clear the execution counts"
