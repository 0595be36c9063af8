"""Hostile input, table-driven: every command, as a careless user or an attacker would try.

Each case runs one command line in a fresh folder holding the files it names
and asserts: the exit status; one line on stderr, ``error: ...``, naming the
offending option or field; no traceback and no Python warning; and, by hashing,
that no file that was there before (inputs included) changed and that no file
was left behind. Cases whose fix lies in another part of the toolbox are
marked ``xfail(strict=True)`` with the part named, so they turn into failures
(and are then unmarked) as soon as that part is fixed.

Then: inputs that must be accepted (a byte order mark), the output rules that
must let a command write (its own earlier output), a closed pipe on stdout,
and Ctrl-C and SIGTERM on a running campaign (prompt stop, no worker left
behind, no output written).
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.app.cli import cli
from omni_toolbox.app.manifest import MANIFEST_NAME
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

REPO = Path(__file__).resolve().parents[2]
ROBOT_TOML = (REPO / "examples" / "default_robot.toml").read_text()


def _gains_text() -> str:
    import dataclasses
    import tempfile

    from omni_toolbox.uncertainty import UncertaintySpec

    gains = dataclasses.replace(
        Gains.default(robot=RobotParams.default()),
        uncertainty=UncertaintySpec.default().to_dict(),
    )
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "g.toml"
        gains.to_toml(path)
        return path.read_text()


GAINS_TOML = _gains_text()


def _robot(**changes: str) -> str:
    """The default robot file with fields replaced by raw TOML values (or added)."""
    lines = []
    for line in ROBOT_TOML.splitlines():
        key = line.split("=")[0].strip()
        if key in changes:
            line = f"{key} = {changes.pop(key)}"
        lines.append(line)
    lines += [f"{key} = {value}" for key, value in changes.items()]
    return "\n".join(lines) + "\n"


def _gains(old: str, new: str) -> str:
    assert old in GAINS_TOML, old
    return GAINS_TOML.replace(old, new, 1)


def _gains_field(table: str, key: str, value: str) -> str:
    """The gains file with ``key`` of ``[table]`` set to the raw TOML ``value``."""
    head, _, rest = GAINS_TOML.partition(f"[{table}]\n")
    body, separator, tail = rest.partition("\n\n")
    lines = [
        f"{key} = {value}" if line.split(" = ")[0] == key else line for line in body.split("\n")
    ]
    assert f"{key} = {value}" in lines, (table, key)
    return head + f"[{table}]\n" + "\n".join(lines) + separator + tail


@dataclass(frozen=True)
class Case:
    """One hostile command line (module docstring)."""

    id: str
    args: tuple[str, ...]
    names: str
    """Text the error line must contain: the option or field the user got wrong."""
    files: dict[str, str | bytes] = field(default_factory=dict)
    status: int = 2
    fixed_in: str | None = None
    """The part of the toolbox whose fix this case waits for (xfail until then)."""
    once: str | None = None
    """Text that must appear exactly once in the error line (a path printed twice)."""


R = {"r.toml": ROBOT_TOML}
G = {"g.toml": GAINS_TOML}
U = {"u.toml": "mass = 0.2\n"}

CASES: list[Case] = [
    # -- robot files, through `robot` (the cheapest command that reads one) ---------------
    Case("robot-missing", ("robot", "--robot", "missing.toml"), "missing.toml"),
    Case("robot-dir", ("robot", "--robot", "."), "--robot"),
    Case("robot-dev-zero", ("robot", "--robot", "/dev/zero"), "/dev/zero: robot file is not"),
    Case("robot-big", ("robot", "--robot", "big.toml"), "big.toml", {"big.toml": "#" * 2_000_000}),
    Case(
        "robot-latin1", ("robot", "--robot", "r.toml"), "not UTF-8", {"r.toml": b"mass = 6 # \xe9"}
    ),
    Case(
        "robot-syntax", ("robot", "--robot", "r.toml"), "not valid TOML", {"r.toml": "mass = = 6"}
    ),
    Case(
        "robot-deep",
        ("robot", "--robot", "r.toml"),
        "nested too deeply",
        {"r.toml": "mass = " + "[" * 100_000 + "]" * 100_000},
    ),
    Case(
        "robot-mass-negative",
        ("robot", "--robot", "r.toml"),
        "mass",
        {"r.toml": _robot(mass="-6.0")},
    ),
    Case(
        "robot-mass-text", ("robot", "--robot", "r.toml"), "mass", {"r.toml": _robot(mass='"six"')}
    ),
    Case("robot-mass-nan", ("robot", "--robot", "r.toml"), "mass", {"r.toml": _robot(mass="nan")}),
    Case("robot-mass-inf", ("robot", "--robot", "r.toml"), "mass", {"r.toml": _robot(mass="inf")}),
    Case(
        "robot-mass-1e400", ("robot", "--robot", "r.toml"), "mass", {"r.toml": _robot(mass="1e400")}
    ),
    Case(
        "robot-mass-huge-integer",
        ("robot", "--robot", "r.toml"),
        "mass",
        {"r.toml": _robot(mass="1" + "0" * 400)},
    ),
    Case(
        "robot-mass-denormal",
        ("robot", "--robot", "r.toml"),
        "mass",
        {"r.toml": _robot(mass="5e-324")},
    ),
    Case(
        "robot-gear-ratio-overflow",
        ("robot", "--robot", "r.toml"),
        "gear_ratio",
        {"r.toml": _robot(gear_ratio="1e200")},
    ),
    Case(
        "robot-unknown-key",
        ("robot", "--robot", "r.toml"),
        "wheels",
        {"r.toml": _robot(wheels="3")},
    ),
    Case(
        "robot-two-wheels",
        ("robot", "--robot", "r.toml"),
        "wheel_angles",
        {"r.toml": _robot(wheel_angles="[0.0, 3.14]")},
    ),
    Case(
        "robot-angles-huge",
        ("robot", "--robot", "r.toml"),
        "wheel_angles",
        {"r.toml": _robot(wheel_angles="[0.0, 1e300, 2e300]")},
    ),
    Case(
        "robot-angles-near-singular",
        ("robot", "--robot", "r.toml"),
        "wheel_angles",
        {"r.toml": _robot(wheel_angles="[0.0, 0.001745, 0.00349]")},
    ),
    Case(
        "robot-angles-text",
        ("robot", "--robot", "r.toml"),
        "wheel_angles",
        {"r.toml": _robot(wheel_angles='"abc"')},
    ),
    Case(
        "robot-voltage-zero",
        ("robot", "--robot", "r.toml"),
        "voltage_limit",
        {"r.toml": _robot(voltage_limit="0")},
    ),
    Case(
        "robot-ppr-zero",
        ("robot", "--robot", "r.toml"),
        "encoder_ppr",
        {"r.toml": _robot(encoder_ppr="0")},
    ),
    Case(
        "robot-ppr-fraction",
        ("robot", "--robot", "r.toml"),
        "encoder_ppr",
        {"r.toml": _robot(encoder_ppr="1.5")},
    ),
    Case(
        "robot-body-radius",
        ("robot", "--robot", "r.toml"),
        "body_radius",
        {"r.toml": _robot(body_radius="-0.15")},
    ),
    Case(
        "robot-back-emf",
        ("robot", "--robot", "r.toml"),
        "back_emf_constant",
        {"r.toml": _robot(back_emf_constant="-0.1")},
    ),
    Case(
        "robot-torque-bool",
        ("robot", "--robot", "r.toml"),
        "torque_constant",
        {"r.toml": _robot(torque_constant="true")},
    ),
    Case("robot-theta-nan", ("robot", "--theta", "nan"), "--theta"),
    Case("robot-theta-inf", ("robot", "--theta", "inf"), "--theta"),
    Case("robot-theta-text", ("robot", "--theta", "abc"), "--theta"),
    # -- derive ------------------------------------------------------------------------------
    Case("derive-angles-text", ("derive", "--wheel-angles", "abc"), "--wheel-angles"),
    Case("derive-angles-empty", ("derive", "--wheel-angles", ""), "--wheel-angles"),
    Case("derive-angles-two", ("derive", "--wheel-angles", "0,120"), "--wheel-angles"),
    Case("derive-samples-zero", ("derive", "--check", "--samples", "0"), "--samples"),
    Case("derive-samples-huge", ("derive", "--check", "--samples", "100000000"), "--samples"),
    Case("derive-markdown-over-robot", ("derive", "--markdown", "r.toml"), "--markdown", R),
    Case(
        "derive-same-outputs", ("derive", "--latex", "a.tex", "--markdown", "a.tex"), "--markdown"
    ),
    Case("derive-markdown-dev-full", ("derive", "--markdown", "/dev/full"), "--markdown"),
    Case("derive-latex-no-folder", ("derive", "--latex", "nodir/x.tex"), "--latex"),
    # -- tune --------------------------------------------------------------------------------
    Case("tune-partial-spec", ("tune", "--settling-time", "1"), "--overshoot"),
    Case(
        "tune-mixed-spec",
        ("tune", "--omega-n", "10", "--zeta", "1", "--crossover", "5"),
        "--omega-n",
    ),
    Case("tune-omega-negative", ("tune", "--omega-n", "-1", "--zeta", "1"), "--omega-n"),
    Case("tune-omega-nan", ("tune", "--omega-n", "nan", "--zeta", "1"), "--omega-n"),
    Case(
        "tune-omega-huge",
        ("tune", "--omega-n", "1e300", "--zeta", "1"),
        "--omega-n",
    ),
    Case("tune-zeta-zero", ("tune", "--omega-n", "10", "--zeta", "0"), "--zeta"),
    Case(
        "tune-settling-zero",
        ("tune", "--settling-time", "0", "--overshoot", "5"),
        "--settling-time",
    ),
    Case("tune-lqr-one-weight", ("tune", "--lqr-q", "1", "--lqr-r", "1"), "--lqr-q"),
    Case("tune-lqr-negative", ("tune", "--lqr-q", "1,-2", "--lqr-r", "1"), "--lqr-q"),
    Case(
        "tune-phase-margin", ("tune", "--crossover", "5", "--phase-margin", "100"), "--phase-margin"
    ),
    Case("tune-rate-zero", ("tune", "--sample-rate", "0"), "--sample-rate"),
    Case("tune-rate-huge", ("tune", "--sample-rate", "1e9"), "--sample-rate"),
    Case("tune-error-bound-two", ("tune", "--error-bound", "1,2"), "--error-bound"),
    Case(
        "tune-envelope-negative", ("tune", "--velocity-envelope", "-1,0,0"), "--velocity-envelope"
    ),
    Case("tune-bound-bogus", ("tune", "--bound", "tight"), "--bound"),
    Case("tune-out-is-robot", ("tune", "--robot", "r.toml", "--out", "r.toml"), "--out", R),
    Case(
        "tune-out-is-uncertainty",
        ("tune", "--uncertainty", "u.toml", "--out", "./u.toml"),
        "--out",
        U,
    ),
    Case(
        "tune-out-over-markdown", ("tune", "--out", "notes.md"), "--out", {"notes.md": "# mine\n"}
    ),
    Case("tune-out-dev-full", ("tune", "--out", "/dev/full"), "--out"),
    Case(
        "tune-uncertainty-range",
        ("tune", "--uncertainty", "u.toml"),
        "mass",
        {"u.toml": "mass = 1.5\n"},
    ),
    Case(
        "tune-uncertainty-key",
        ("tune", "--uncertainty", "u.toml"),
        "masss",
        {"u.toml": "masss = 0.1\n"},
    ),
    Case(
        "tune-uncertainty-force",
        ("tune", "--uncertainty", "u.toml"),
        "force",
        {"u.toml": "force = -2.0\n"},
    ),
    Case(
        "tune-robot-denormal-mass",
        ("tune", "--robot", "r.toml"),
        "mass",
        {"r.toml": _robot(mass="5e-324")},
    ),
    Case(
        "tune-robot-gear-overflow",
        ("tune", "--robot", "r.toml"),
        "gear_ratio",
        {"r.toml": _robot(gear_ratio="1e200")},
    ),
    # -- simulate ----------------------------------------------------------------------------
    Case("simulate-no-scenario", ("simulate",), "--scenario"),
    Case("simulate-scenario-bogus", ("simulate", "--scenario", "square"), "--scenario"),
    Case(
        "simulate-controller-bogus",
        ("simulate", "--scenario", "line", "--controller", "lqr"),
        "--controller",
    ),
    Case(
        "simulate-duration-negative",
        ("simulate", "--scenario", "line", "--duration", "-1"),
        "--duration",
    ),
    Case(
        "simulate-duration-nan",
        ("simulate", "--scenario", "line", "--duration", "nan"),
        "--duration",
    ),
    Case(
        "simulate-duration-huge",
        ("simulate", "--scenario", "line", "--duration", "1e9"),
        "--duration",
    ),
    Case(
        "simulate-rate-negative",
        ("simulate", "--scenario", "line", "--sample-rate", "-5"),
        "--sample-rate",
    ),
    Case(
        "simulate-cutoff-negative",
        ("simulate", "--scenario", "line", "--sensing", "encoder", "--cutoff", "-1"),
        "--cutoff",
    ),
    Case(
        "simulate-cutoff-nyquist",
        ("simulate", "--scenario", "line", "--sensing", "encoder", "--cutoff", "600"),
        "--cutoff",
    ),
    Case(
        "simulate-load-kind",
        ("simulate", "--scenario", "line", "--disturbance", "wind:fx=1"),
        "--disturbance",
    ),
    Case(
        "simulate-load-text",
        ("simulate", "--scenario", "line", "--disturbance", "constant:fx=abc"),
        "--disturbance",
    ),
    Case(
        "simulate-load-twice",
        (
            "simulate",
            "--scenario",
            "line",
            "--disturbance",
            "constant:fx=1",
            "--disturbance",
            "constant:fy=1",
        ),
        "--disturbance",
    ),
    Case(
        "simulate-load-huge",
        ("simulate", "--scenario", "line", "--disturbance", "constant:fx=1e300"),
        "fx",
    ),
    Case(
        "simulate-csv-is-robot",
        ("simulate", "--scenario", "line", "--robot", "r.toml", "--csv", "r.toml"),
        "--csv",
        R,
    ),
    Case(
        "simulate-csv-is-gains",
        ("simulate", "--scenario", "line", "--gains", "g.toml", "--csv", "g.toml"),
        "--csv",
        G,
    ),
    Case(
        "simulate-csv-is-plant",
        ("simulate", "--scenario", "line", "--plant-robot", "r.toml", "--csv", "./r.toml"),
        "--csv",
        R,
    ),
    Case(
        "simulate-same-outputs",
        ("simulate", "--scenario", "line", "--csv", "x.png", "--plot", "x.png"),
        "--plot",
    ),
    Case(
        "simulate-csv-dev-full", ("simulate", "--scenario", "line", "--csv", "/dev/full"), "--csv"
    ),
    Case("simulate-plot-suffix", ("simulate", "--scenario", "line", "--plot", "out.txt"), "--plot"),
    Case(
        "simulate-csv-over-robot", ("simulate", "--scenario", "line", "--csv", "r.toml"), "--csv", R
    ),
    Case(
        "simulate-csv-no-folder",
        ("simulate", "--scenario", "line", "--csv", "nodir/x.csv"),
        "--csv",
    ),
    Case(
        "simulate-gains-negative-kp",
        ("simulate", "--scenario", "line", "--gains", "g.toml"),
        "kp",
        {"g.toml": _gains_field("x", "kp", "-1.0")},
    ),
    Case(
        "simulate-gains-missing-key",
        ("simulate", "--scenario", "line", "--gains", "g.toml"),
        "sample_time",
        {"g.toml": GAINS_TOML.replace("sample_time", "sample_tim", 1)},
    ),
    Case(
        "simulate-gains-rho-zero",
        ("simulate", "--scenario", "line", "--gains", "g.toml"),
        "rho",
        {"g.toml": _gains_field("x", "rho", "0.0")},
    ),
    Case(
        "simulate-gains-bad-robot-table",
        ("simulate", "--scenario", "line", "--gains", "g.toml"),
        "mass",
        {"g.toml": _gains_field("robot", "mass", "-6.0")},
        once="g.toml",
    ),
    Case(
        "simulate-gains-bad-uncertainty-table",
        ("simulate", "--scenario", "line", "--gains", "g.toml"),
        "uncertainty",
        {"g.toml": _gains_field("uncertainty", "mass", "7.0")},
    ),
    Case(
        "simulate-gains-dev-zero",
        ("simulate", "--scenario", "line", "--gains", "/dev/zero"),
        "/dev/zero",
    ),
    Case(
        "simulate-plant-missing",
        ("simulate", "--scenario", "line", "--plant-robot", "p.toml"),
        "p.toml",
    ),
    # -- export ------------------------------------------------------------------------------
    Case("export-prefix-digit", ("export", "--prefix", "1abc"), "--prefix"),
    Case("export-prefix-long", ("export", "--prefix", "a" * 300), "--prefix"),
    Case("export-prefix-path", ("export", "--prefix", "../evil"), "--prefix"),
    Case("export-out-is-file", ("export", "--out", "a_file"), "--out", {"a_file": "mine\n"}),
    Case(
        "export-over-user-files",
        ("export", "--out", "fw"),
        "fw/Makefile",
        {"fw/Makefile": "all:\n\techo mine\n", "fw/example/main.c": "int main(void){return 0;}\n"},
    ),
    Case(
        "export-over-foreign-manifest",
        ("export", "--out", "fw"),
        MANIFEST_NAME,
        {f"fw/{MANIFEST_NAME}": "not json"},
    ),
    Case("export-controller-bogus", ("export", "--controller", "smc"), "--controller"),
    Case("export-real-bogus", ("export", "--real", "half"), "--real"),
    Case(
        "export-gains-negative",
        ("export", "--gains", "g.toml"),
        "kp",
        {"g.toml": _gains_field("x", "kp", "-1.0")},
    ),
    Case("export-robot-missing", ("export", "--robot", "missing.toml"), "missing.toml"),
    # -- design ------------------------------------------------------------------------------
    Case("design-out-is-file", ("design", "--out", "a_file"), "--out", {"a_file": "mine\n"}),
    Case(
        "design-over-user-gains",
        ("design", "--out", "d"),
        "d/gains.toml",
        {"d/gains.toml": "# mine\n"},
    ),
    Case(
        "design-over-edited-c",
        ("design", "--out", "d"),
        "d/c/ismc/omni_ismc.c",
        {"d/c/ismc/omni_ismc.c": "/* hand-edited */\n"},
    ),
    Case("design-partial-spec", ("design", "--crossover", "5"), "--phase-margin"),
    Case("design-rate-zero", ("design", "--sample-rate", "0"), "--sample-rate"),
    Case("design-robot-missing", ("design", "--robot", "missing.toml"), "missing.toml"),
    Case(
        "design-uncertainty-key",
        ("design", "--uncertainty", "u.toml"),
        "masss",
        {"u.toml": "masss = 1\n"},
    ),
    # -- robustness --------------------------------------------------------------------------
    Case("robustness-samples-zero", ("robustness", "--samples", "0"), "--samples"),
    Case("robustness-samples-huge", ("robustness", "--samples", "100000000"), "--samples"),
    Case("robustness-workers-zero", ("robustness", "--workers", "0"), "--workers"),
    Case("robustness-workers-huge", ("robustness", "--workers", "100000"), "--workers"),
    Case("robustness-duration-short", ("robustness", "--duration", "0.5"), "--duration"),
    Case("robustness-duration-huge", ("robustness", "--duration", "1e9"), "--duration"),
    Case("robustness-duration-nan", ("robustness", "--duration", "nan"), "--duration"),
    Case(
        "robustness-out-proc", ("robustness", "--samples", "2", "--out", "/proc/omni-out"), "--out"
    ),
    Case(
        "robustness-out-is-file", ("robustness", "--out", "a_file"), "--out", {"a_file": "mine\n"}
    ),
    Case(
        "robustness-over-user-json",
        ("robustness", "--out", "rb"),
        "rb/robustness.json",
        {"rb/robustness.json": "{}\n"},
    ),
    Case("robustness-seed-negative", ("robustness", "--seed", "-1"), "--seed"),
    Case("robustness-controller-bogus", ("robustness", "--controller", "lqr"), "--controller"),
    Case("robustness-scenario-bogus", ("robustness", "--scenario", "none"), "--scenario"),
    Case(
        "robustness-uncertainty-key",
        ("robustness", "--uncertainty", "u.toml"),
        "masss",
        {"u.toml": "masss = 0.1\n"},
    ),
    Case("robustness-gains-missing", ("robustness", "--gains", "missing.toml"), "missing.toml"),
    Case("robustness-gains-is-dir", ("robustness", "--gains", "."), "."),
    # -- the group ---------------------------------------------------------------------------
    Case("unknown-command", ("no-such-command",), "no-such-command"),
    Case("unknown-option", ("robot", "--robott", "r.toml"), "--robott"),
]


def _snapshot(root: Path) -> dict[str, str]:
    return {
        str(path.relative_to(root)): hashlib.sha256(path.read_bytes()).hexdigest()
        for path in sorted(root.rglob("*"))
        if path.is_file()
    }


def _params() -> list[object]:
    marks = []
    for case in CASES:
        extra = [pytest.mark.xfail(strict=True, reason=f"fixed in {case.fixed_in}")]
        marks.append(pytest.param(case, id=case.id, marks=extra if case.fixed_in else []))
    return marks


def test_the_table_is_large_and_covers_every_command() -> None:
    assert len(CASES) >= 80
    assert len({case.id for case in CASES}) == len(CASES)
    commands = {case.args[0] for case in CASES}
    assert {"robot", "derive", "tune", "simulate", "export", "design", "robustness"} <= commands


@pytest.mark.parametrize("case", _params())
def test_hostile_input_gets_one_clear_line(
    case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    for name, content in case.files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
    before = _snapshot(tmp_path)
    result = CliRunner().invoke(cli, list(case.args))
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == case.status, (result.stdout, result.stderr)
    assert isinstance(result.exception, SystemExit | None), repr(result.exception)
    assert "Traceback" not in result.output
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: "), lines[0]
    assert case.names in lines[0], lines[0]
    if case.once is not None:
        assert lines[0].count(case.once) == 1, lines[0]
    assert _snapshot(tmp_path) == before, "a file was changed or left behind"


# -- inputs and outputs that must be accepted ----------------------------------------------


def test_a_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "r.toml"
    path.write_bytes(b"\xef\xbb\xbf" + _robot(mass="12.0").encode())
    result = CliRunner().invoke(cli, ["robot", "--robot", str(path)])
    assert result.exit_code == 0, result.stderr
    assert "mass                 12.0" in result.stdout
    assert result.stderr == ""


def test_export_rewrites_its_own_output_but_not_an_edited_file(tmp_path: Path) -> None:
    out = tmp_path / "fw"
    (tmp_path / "fw").mkdir()
    keep = out / "notes.txt"  # a file of the user's that the export does not write
    keep.write_text("mine\n")
    first = CliRunner().invoke(cli, ["export", "--out", str(out)])
    assert first.exit_code == 0, first.stderr
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert set(manifest["files"]) == {
        "omni_ismc.h",
        "omni_ismc.c",
        "Makefile",
        "CMakeLists.txt",
        "example/main.c",
    }
    assert (
        manifest["files"]["Makefile"] == hashlib.sha256((out / "Makefile").read_bytes()).hexdigest()
    )
    again = CliRunner().invoke(cli, ["export", "--out", str(out)])
    assert again.exit_code == 0, again.stderr
    edited = out / "omni_ismc.c"
    edited.write_text(edited.read_text() + "/* tuned by hand */\n")
    before = _snapshot(tmp_path)
    refused = CliRunner().invoke(cli, ["export", "--out", str(out)])
    assert refused.exit_code == 2
    assert "omni_ismc.c" in refused.stderr and "--force" in refused.stderr
    assert _snapshot(tmp_path) == before
    forced = CliRunner().invoke(cli, ["export", "--out", str(out), "--force"])
    assert forced.exit_code == 0, forced.stderr
    assert "tuned by hand" not in edited.read_text()
    assert keep.read_text() == "mine\n"


def test_the_manifest_names_exactly_what_an_export_writes(tmp_path: Path) -> None:
    from omni_toolbox.app.manifest import export_file_names
    from omni_toolbox.codegen import export_controller

    for kind in ("ismc", "pid"):
        result = export_controller(
            RobotParams.default(), Gains.default(), tmp_path / kind, kind=kind, prefix="bot"
        )
        written = {p.relative_to(result.directory).as_posix() for p in result.files}
        assert written == set(export_file_names("bot", kind))


def test_tune_replaces_its_own_gains_file(tmp_path: Path) -> None:
    out = tmp_path / "g.toml"
    for _ in range(2):
        result = CliRunner().invoke(cli, ["tune", "--out", str(out), "--allow-saturation"])
        assert result.exit_code == 0, result.stderr
    assert Gains.from_toml(out).sample_time == pytest.approx(1e-3)
    assert [p.name for p in tmp_path.iterdir()] == ["g.toml"]  # no temporary file left


def test_json_output_is_standard_json(tmp_path: Path) -> None:
    # A PID campaign has no s / Phi: every such figure must be null, never NaN.
    args = ["robustness", "--samples", "3", "--duration", "1.5", "--workers", "1"]
    result = CliRunner().invoke(cli, [*args, "--controller", "pid", "--json"])
    assert result.exit_code == 0, result.stderr
    json.loads(result.stdout, parse_constant=_refuse_constant)
    tuned = CliRunner().invoke(cli, ["tune", "--json", "--allow-saturation"])
    assert tuned.exit_code == 0, tuned.stderr
    json.loads(tuned.stdout, parse_constant=_refuse_constant)


def _refuse_constant(name: str) -> None:
    raise AssertionError(f"not JSON: {name}")


# -- the process: pipes and signals ---------------------------------------------------------


def _command(*args: str) -> list[str]:
    return [sys.executable, "-m", "omni_toolbox", *args]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO)}


def test_a_closed_pipe_is_not_an_error() -> None:
    process = subprocess.Popen(
        _command("robot"), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env()
    )
    assert process.stdout is not None and process.stderr is not None
    process.stdout.readline()
    process.stdout.close()  # like `| head -1`
    status = process.wait(timeout=60)
    error = process.stderr.read().decode()
    process.stderr.close()
    assert status == 0, error
    assert error == ""


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid``, from /proc."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="ascii", errors="replace") as stream:
                fields = stream.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(entry))
    return found


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as stream:
            state = stream.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
@pytest.mark.parametrize(
    "signal_number", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"]
)
def test_a_campaign_stops_promptly_and_leaves_nothing(signal_number: int, tmp_path: Path) -> None:
    out = tmp_path / "rb"
    process = subprocess.Popen(
        _command("robustness", "--samples", "5000", "--workers", "2", "--out", str(out)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=_env(),
        cwd=tmp_path,
    )
    try:
        deadline = time.monotonic() + 300
        workers: list[int] = []
        while time.monotonic() < deadline and len(workers) < 2:
            assert process.poll() is None, "the campaign ended before it could be interrupted"
            time.sleep(0.2)
            workers = _children(process.pid)
        assert len(workers) >= 2, "no worker processes were started"
        time.sleep(1.0)  # let the workers get into their chunks
        workers = _children(process.pid)
        start = time.monotonic()
        process.send_signal(signal_number)
        _, error = process.communicate(timeout=30)
        elapsed = time.monotonic() - start
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert elapsed < 2.0, f"took {elapsed:.2f} s to stop"
    assert process.returncode == 128 + signal_number
    assert not [pid for pid in workers if _alive(pid)], "a worker process was left behind"
    last = error.decode().strip().splitlines()[-1]
    assert last.startswith("error: interrupted by"), last
    assert not out.exists() or not any(out.iterdir()), "an output was written"


@pytest.mark.slow
def test_a_corrupted_compile_cache_heals_itself(tmp_path: Path) -> None:
    # Truncated libraries in the cache (a full disk, an interrupted copy) must be rebuilt
    # with one note naming the cache, not crash every later run (SIGBUS, "invalid ELF header").
    cache = tmp_path / "cache"
    env = {**_env(), "OMNI_TOOLBOX_CACHE": str(cache)}
    args = _command("simulate", "--scenario", "line", "--controller", "pid", "--duration", "1.5")
    first = subprocess.run(args, capture_output=True, text=True, env=env, check=False)
    assert first.returncode == 0, first.stderr
    libraries = [path for path in cache.rglob("*.so") if path.is_file()]
    assert libraries, "nothing was cached"
    for path in libraries:
        path.write_bytes(path.read_bytes()[:100])
    second = subprocess.run(args, capture_output=True, text=True, env=env, check=False)
    assert second.returncode == 0, second.stderr
    assert second.stdout == first.stdout
    notes = [line for line in second.stderr.splitlines() if line.strip()]
    assert len(notes) == 1 and str(cache) in notes[0], second.stderr
