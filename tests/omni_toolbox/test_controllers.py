"""The controller registry against the laws, and the one-list rule it exists for."""

from __future__ import annotations

import ast
from pathlib import Path
from typing import get_args

import casadi as ca
import numpy as np
import pytest

from omni_toolbox import controllers, laws
from omni_toolbox.controllers import CONTROLLERS, ControllerName
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.laws.expressions import BUILDERS
from omni_toolbox.signals import LAW_PARAMETER_LAYOUT

REPO = Path(__file__).resolve().parents[2]
LIBRARY = ("omni_toolbox", "design", "derivation")
MAX_LITERAL_FILES = 6


def test_the_name_type_builders_and_controllers_are_one_list() -> None:
    assert tuple(CONTROLLERS) == get_args(ControllerName)
    assert tuple(BUILDERS) == tuple(CONTROLLERS)
    assert tuple(CONTROLLERS) == laws.LAW_KINDS


def _gains_read(kind: str) -> set[str]:
    """The per-axis gains of ``p`` that the law's outputs depend on (CasADi's sparsity)."""
    function = laws.parametric_law_function(kind, (0.0, 2.0944, 4.18879))
    p = ca.SX.sym("p", LAW_PARAMETER_LAYOUT.size)
    symbols = [ca.SX.sym(n, function.size1_in(i)) for i, n in enumerate(function.name_in()[:4])]
    outputs = ca.vertcat(*function.call([*symbols, p]))
    used = np.array(ca.DM(ca.jacobian(outputs, p).sparsity(), 1)).any(axis=0)
    read = {name for name, flag in zip(laws.LAW_PARAMETERS, used, strict=True) if flag}
    gains = {f"{g}_{a}" for g in laws.GAIN_NAMES for a in ("x", "y", "theta")}
    return read & gains


@pytest.mark.parametrize("kind", tuple(CONTROLLERS))
def test_each_law_reads_exactly_the_gains_its_entry_lists(kind: str) -> None:
    entry = controllers.controller(kind)
    expected = {f"{g}_{a}" for g in entry.gains for a in ("x", "y", "theta")}
    assert _gains_read(kind) == expected


@pytest.mark.parametrize("kind", tuple(CONTROLLERS))
def test_the_state_of_each_law_is_its_entry_s(kind: str) -> None:
    entry = controllers.controller(kind)
    function = laws.parametric_law_function(kind, (0.0, 2.0944, 4.18879))
    assert function.size1_in(0) == len(entry.state_names) == laws.state_size(kind)
    assert laws.state_names(kind) == entry.state_names
    # The boundary-layer flag is the gains' phi, and every gain is one of p's.
    assert entry.boundary_layer == ("phi" in entry.gains)
    assert set(entry.gains) <= set(laws.GAIN_NAMES)


def test_every_gain_of_p_is_read_by_some_controller() -> None:
    read = {g for entry in CONTROLLERS.values() for g in entry.gains}
    assert read == set(laws.GAIN_NAMES)


def test_capability_queries() -> None:
    assert controllers.names() == ("ismc", "pid", "smc", "sta")
    assert controllers.names(exportable=True) == ("ismc", "pid", "sta")
    assert controllers.names(exportable=True, fixed_point=True) == ("ismc", "pid")
    assert controllers.names(certifiable=True) == ("ismc",)
    assert controllers.names(boundary_layer=True) == ("ismc", "smc")
    with pytest.raises(ParameterError, match="unknown controller capability 'fast'"):
        controllers.names(fast=True)
    with pytest.raises(ParameterError, match=r"one of ismc, pid, smc, sta, got 'lqr'"):
        controllers.controller("lqr")


def _literal_files() -> dict[str, list[int]]:
    """Library files with a controller name as a string constant (docstrings aside)."""
    found: dict[str, list[int]] = {}
    for package in LIBRARY:
        for path in sorted((REPO / package).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            docstrings = {
                id(node.body[0].value)
                for node in ast.walk(tree)
                if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef)
                and node.body
                and isinstance(node.body[0], ast.Expr)
                and isinstance(node.body[0].value, ast.Constant)
            }
            lines = [
                node.lineno
                for node in ast.walk(tree)
                if isinstance(node, ast.Constant)
                and node.value in CONTROLLERS
                and id(node) not in docstrings
            ]
            if lines:
                found[str(path.relative_to(REPO))] = lines
    return found


def test_controller_names_are_literals_in_few_library_files() -> None:
    found = _literal_files()
    assert "omni_toolbox/controllers.py" in found  # the scan sees the registry itself
    assert len(found) <= MAX_LITERAL_FILES, found
