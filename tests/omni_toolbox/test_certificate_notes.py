"""Gains marked not certified are said so by simulate, robustness, export and design."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.app.cli import cli
from omni_toolbox.app.notes import certificate_note, certificate_reason
from omni_toolbox.gains import Gains

REASON = "not certified: the drives saturate (wheel 2 needs 31 V of 24 V on line at t = 0 s)"


@pytest.fixture
def uncertified(tmp_path: Path) -> Path:
    path = tmp_path / "gains.toml"
    dataclasses.replace(Gains.default(), certified=False, certificate=REASON).to_toml(path)
    return path


def test_the_note_names_the_reason_and_only_for_uncertified_gains() -> None:
    gains = dataclasses.replace(Gains.default(), certified=False, certificate=REASON)
    assert certificate_reason(gains) == REASON.removeprefix("not certified: ")
    note = certificate_note(gains)
    assert note is not None and "NOT CERTIFIED, so |s| <= Phi" in note
    assert note.endswith(", because " + REASON.removeprefix("not certified: "))
    assert certificate_note(Gains.default()) is None  # unknown: nothing was claimed
    certified = dataclasses.replace(Gains.default(), certified=True, certificate="certified")
    assert certificate_note(certified) is None
    bare = dataclasses.replace(Gains.default(), certified=False, certificate="")
    assert certificate_reason(bare) == "no reason recorded"


def test_simulate_says_so(uncertified: Path) -> None:
    args = ["simulate", "--scenario", "line", "--controller", "ismc", "--gains", str(uncertified)]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    assert "because the drives saturate" in result.stderr
    assert "NOT CERTIFIED" not in result.stdout  # the table stays clean


def test_robustness_says_so_in_the_table_and_the_json(uncertified: Path, tmp_path: Path) -> None:
    args = ["robustness", "--samples", "2", "--duration", "1.5", "--workers", "1"]
    args += ["--gains", str(uncertified)]
    table = CliRunner().invoke(cli, args)
    assert table.exit_code == 0, table.output
    assert table.stdout.startswith("NOT CERTIFIED: the fractions")
    assert "because the drives saturate" in table.stdout.splitlines()[0]
    assert "NOT CERTIFIED" in table.stderr
    out = tmp_path / "campaign"
    as_json = CliRunner().invoke(cli, [*args, "--json", "--out", str(out)])
    assert as_json.exit_code == 0, as_json.output
    for text in (as_json.stdout, (out / "robustness.json").read_text()):
        info = json.loads(text, parse_constant=lambda name: pytest.fail(f"non-standard {name}"))
        assert info["gains_certified"] is False and info["gains_certificate"] == REASON


def test_export_says_so(uncertified: Path, tmp_path: Path) -> None:
    args = ["export", "--gains", str(uncertified), "--out", str(tmp_path / "c")]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    assert "because the drives saturate" in result.stderr
