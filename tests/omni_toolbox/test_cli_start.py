"""``--start`` and ``--join-time`` on the command line: tune, simulate, robustness, design."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.app.cli import cli
from omni_toolbox.gains import Gains


def _run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli, list(args))
    return result.exit_code, result.stdout, result.stderr


def test_tune_at_the_papers_bandwidth_certifies_with_the_shaped_start(tmp_path: Path) -> None:
    out = tmp_path / "gains.toml"
    code, stdout, _ = _run("tune", "--start", "shaped", "--out", str(out), "--json")
    assert code == 0
    data = json.loads(stdout)
    assert data["certified"] is True and data["start"] == "shaped"
    assert data["spec"]["omega_n"] == 10.0
    assert data["initial_error"] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert len(data["join_time"]) == 2 and all(0.3 < t < 2.0 for t in data["join_time"])
    assert "with the shaped start (joined by" in data["certificate"]
    gains = Gains.from_toml(out)
    assert gains.certified is True and gains.spec["join_time"] == data["join_time"]


def test_the_step_refusal_names_the_shaped_start_that_certifies() -> None:
    code, _, stderr = _run("tune")
    assert code == 2 and stderr.count("\n") == 1
    assert "the same command with --start shaped certifies" in stderr
    # The command it names does certify.
    assert _run("tune", "--start", "shaped")[0] == 0


def test_a_given_join_time_is_used_and_checked(tmp_path: Path) -> None:
    code, stdout, _ = _run("tune", "--start", "shaped", "--join-time", "1.5,2", "--json")
    assert code == 0 and json.loads(stdout)["join_time"] == [1.5, 2.0]
    for text, message in (
        ("0", "--join-time 0: expected seconds > 0"),
        ("1_0", "--join-time 1_0: expected seconds > 0"),
        ("nan", "--join-time nan: expected seconds > 0"),
        ("1,2,3", "error: --join-time (3 values): give one, or one per design scenario (2)"),
        ("9", "error: --join-time 9.0 on line: expected seconds in (0, 4]"),
    ):
        code, _, stderr = _run("tune", "--start", "shaped", "--join-time", text)
        assert code == 2 and message in stderr and "Traceback" not in stderr, text
    code, _, stderr = _run("tune", "--join-time", "1")
    assert code == 2 and "--join-time 1: applies to --start shaped only" in stderr


def test_simulate_replays_the_join_time_the_gains_record(tmp_path: Path) -> None:
    out = tmp_path / "gains.toml"
    assert _run("tune", "--start", "shaped", "--out", str(out))[0] == 0
    join = Gains.from_toml(out).spec["join_time"][0]
    code, stdout, stderr = _run(
        "simulate", "--scenario", "line", "--gains", str(out), "--start", "shaped"
    )
    assert code == 0 and "scenario line, shaped start" in stdout
    assert f"joins the path by {join:.3g} s (recorded in the gains)" in stderr
    assert "certificate does not cover" not in stderr
    # The robot starts on the reference: the largest error is a small fraction of the paper's
    # 17 cm start (the certificate's proven peak on the box is about 1 mm).
    peak = next(
        line for line in stdout.splitlines() if line.startswith("max |e| (incl. initial offset) y")
    )
    assert float(peak.split()[-1]) < 2e-3
    code, _, stderr = _run("simulate", "--scenario", "line", "--gains", str(out))
    assert code == 0 and "certified for the shaped start; this run uses the step start" in stderr
    code, _, stderr = _run(
        "simulate",
        "--scenario",
        "line",
        "--gains",
        str(out),
        "--start",
        "shaped",
        "--join-time",
        "1.5",
    )
    assert (
        code == 0
        and f"certified for the join of {join:.3g} s on line; this run joins by 1.5 s" in stderr
    )


@pytest.mark.slow
def test_robustness_with_the_shaped_start(tmp_path: Path) -> None:
    code, stdout, stderr = _run(
        "robustness", "--samples", "8", "--start", "shaped", "--scenario", "circle", "--json"
    )
    assert code == 0, stderr
    summary = json.loads(stdout)
    assert "shaped start on circle" in stderr
    assert summary["gains_certified"] is True
    assert summary["fraction_met_layer"] == 1.0 and summary["fraction_met_bound"] == 1.0
