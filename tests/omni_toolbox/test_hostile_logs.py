"""Hostile logs and profiles (issue 24): what ``identify``, ``play`` and ``excite`` read or write.

Each row is a command line on files prepared in a fresh folder; each must end
with exit status 2 and one ``error:`` line holding the expected fragments (the
file, the line or row, the column, the rule), no traceback, and every file that
was there before unchanged (no output written). Rules (also for waypoint CSVs):

* a number is a plain decimal ``[+-]digits[.digits][e[+-]digits]``: no digit
  separators (``1_000``, which Python's ``float`` accepts), no other scripts' digits;
* a line separated by tabs, semicolons or vertical bars instead of commas is
  named as a delimiter problem (with the line);
* the ``u_i`` of a log or profile are volts within the robot's ``voltage_limit``
  (a value over 20 times the limit that would be within it in mV: "millivolts");
* ``excite`` writes at least the 200 samples a log for ``identify`` needs, and
  neither ``excite`` nor ``play`` replaces an existing file without ``--force``.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from omni_toolbox.app.cli import cli
from tests.omni_toolbox.test_identify import GUESS

HEADER = "t,u_1,u_2,u_3,count_1,count_2,count_3"
PROFILE_HEADER = "t,u_1,u_2,u_3"


def _rows(count: int = 300, *, volts: float = 3.0) -> list[str]:
    """A plausible log body: 1 kHz, voltages within 12 V, counts that move."""
    t = np.arange(count) * 1e-3
    return [
        f"{k * 1e-3:.3f},{volts * np.sin(9 * tk):.6f},{volts * np.cos(5 * tk):.6f},"
        f"{-volts * np.sin(3 * tk):.6f},{3 * k},{-2 * k},{k}"
        for k, tk in enumerate(t)
    ]


def _log(edit: Callable[[list[str]], list[str]] | None = None, *, header: str = HEADER) -> str:
    lines = [header, *_rows()]
    return "\n".join(edit(lines) if edit else lines) + "\n"


def _replace(line: int, old: str, new: str) -> Callable[[list[str]], list[str]]:
    """Replace the first ``old`` on file line ``line`` (1-based: the header is line 1)."""

    def edit(lines: list[str]) -> list[str]:
        lines = list(lines)
        assert old in lines[line - 1]
        lines[line - 1] = lines[line - 1].replace(old, new, 1)
        return lines

    return edit


def _field(line: int, column: int, value: str) -> Callable[[list[str]], list[str]]:
    """Set field ``column`` (0-based) of file line ``line`` to ``value``."""

    def edit(lines: list[str]) -> list[str]:
        lines = list(lines)
        fields = lines[line - 1].split(",")
        fields[column] = value
        lines[line - 1] = ",".join(fields)
        return lines

    return edit


def _profile(lines: list[str]) -> list[str]:
    return [",".join(line.split(",")[:4]) for line in lines]


def _millivolts(lines: list[str]) -> list[str]:
    out = [lines[0]]
    for line in lines[1:]:
        fields = line.split(",")
        fields[1:4] = [f"{1000 * float(v):.3f}" for v in fields[1:4]]
        out.append(",".join(fields))
    return out


def _semicolons(lines: list[str]) -> list[str]:
    return [line.replace(",", ";").replace(".", ",") for line in lines]


def _tabs(lines: list[str]) -> list[str]:
    return [line.replace(",", "\t") for line in lines]


FILES: dict[str, str] = {
    "underscore.csv": _log(_field(7, 1, "1_000")),
    "underscore_count.csv": _log(_field(12, 4, "3_0")),
    "arabic.csv": _log(_field(10, 4, "٢٤")),
    "tabs.csv": _log(_tabs),
    "semicolons.csv": _log(_semicolons),
    "semicolon_row.csv": _log(_replace(8, ",", ";")),
    "millivolts.csv": _log(_millivolts),
    "over_limit.csv": _log(_field(20, 1, "13.5")),
    "good.csv": _log(),
    "profile_underscore.csv": _log(lambda lines: _replace(5, "0.003", "0.00_3")(_profile(lines))),
    "profile_millivolts.csv": _log(lambda lines: _millivolts(_profile(lines))),
    "profile_tabs.csv": _log(lambda lines: _tabs(_profile(lines))),
    "profile.csv": _log(_profile),
    "mine.csv": "my own notes, not a profile\n",
}

CASES: list[tuple[str, list[str], list[str]]] = [
    # (id, arguments, fragments of the one error line)
    ("1_000 in u", ["identify", "underscore.csv"], ["underscore.csv: line 7, column 'u_1'", "'_'"]),
    ("1_000 in count", ["identify", "underscore_count.csv"], ["line 12, column 'count_1'", "3_0"]),
    ("other digits", ["identify", "arabic.csv"], ["arabic.csv: column 'count_1'", "line 10"]),
    ("tabs", ["identify", "tabs.csv"], ["tabs.csv: line 1 is separated by tabs, not commas"]),
    ("semicolons", ["identify", "semicolons.csv"], ["line 1 is separated by semicolons"]),
    ("one row ;", ["identify", "semicolon_row.csv"], ["line 8 is separated by semicolons"]),
    ("millivolts", ["identify", "millivolts.csv"], ["millivolts.csv: column 'u_", "millivolts"]),
    ("over limit", ["identify", "over_limit.csv"], ["column 'u_1' row 19: 13.5 V", "limit 12"]),
    (
        "validate mV",
        ["identify", "good.csv", "--validate", "millivolts.csv"],
        ["millivolts.csv: column 'u_", "voltage_limit 12 V"],
    ),
    (
        "play 1_000",
        ["play", "profile_underscore.csv", "--out", "new.csv"],
        ["profile_underscore.csv: line 5, column 't'", "0.00_3"],
    ),
    (
        "play mV",
        ["play", "profile_millivolts.csv", "--out", "new.csv"],
        ["profile_millivolts.csv: column 'u_", "millivolts", "profile voltages"],
    ),
    ("play tabs", ["play", "profile_tabs.csv", "--out", "new.csv"], ["separated by tabs"]),
    (
        "excite 3 samples",
        ["excite", "--duration", "3", "--sample-rate", "1", "--out", "new.csv"],
        ["--duration 3 s at --sample-rate 1 Hz gives 3 samples", "at least 200"],
    ),
    (
        "excite 150 samples",
        ["excite", "--duration", "0.15", "--out", "new.csv"],
        ["gives 150 samples", "--duration >= 0.2 s"],
    ),
    (
        "excite over a user file",
        ["excite", "--duration", "5", "--out", "mine.csv"],
        ["--out mine.csv: exists; give --force to replace it"],
    ),
    (
        "excite over a profile",
        ["excite", "--duration", "5", "--out", "profile.csv"],
        ["--out profile.csv: exists; give --force"],
    ),
    (
        "play over a user file",
        ["play", "profile.csv", "--out", "mine.csv"],
        ["--out mine.csv: exists; give --force to replace it"],
    ),
]


def _hashes(root: Path) -> dict[str, str]:
    return {
        path.name: hashlib.sha256(path.read_bytes()).hexdigest() for path in sorted(root.iterdir())
    }


@pytest.fixture
def folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    for name, text in FILES.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    GUESS.to_toml(tmp_path / "robot.toml")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize(("case", "arguments", "fragments"), CASES, ids=[c[0] for c in CASES])
def test_refused_in_one_line(
    folder: Path, case: str, arguments: list[str], fragments: list[str]
) -> None:
    before = _hashes(folder)
    if arguments[0] == "identify":
        arguments = [*arguments, "--robot", "robot.toml"]
    result = CliRunner().invoke(cli, arguments)
    assert result.exit_code == 2, (case, result.output)
    assert result.output.startswith("error: "), result.output
    assert result.output.count("\n") == 1, result.output
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in result.output, (fragment, result.output)
    assert _hashes(folder) == before


def test_the_good_files_pass_and_force_replaces(folder: Path) -> None:
    """The controls: the same files unedited are read, and --force replaces as its help says."""
    result = CliRunner().invoke(cli, ["play", "profile.csv", "--out", "new.csv"])
    assert result.exit_code == 0, result.output
    again = CliRunner().invoke(cli, ["play", "profile.csv", "--out", "new.csv"])
    assert again.exit_code == 2 and "--out new.csv: exists" in again.output
    forced = CliRunner().invoke(cli, ["play", "profile.csv", "--out", "mine.csv", "--force"])
    assert forced.exit_code == 0, forced.output
    assert (folder / "mine.csv").read_text().startswith("t,u_1,u_2,u_3,phi_1")
    excite = CliRunner().invoke(cli, ["excite", "--duration", "5", "--out", "ex.csv"])
    assert excite.exit_code == 0, excite.output
    assert "5001 samples" in excite.output
    forced = CliRunner().invoke(
        cli, ["excite", "--duration", "5", "--out", "profile.csv", "--force"]
    )
    assert forced.exit_code == 0, forced.output
    assert len((folder / "profile.csv").read_text().splitlines()) == 5002
    for option in ("excite", "play"):
        help_text = " ".join(CliRunner().invoke(cli, [option, "--help"]).output.split())
        assert "without it an existing file is never replaced" in help_text
