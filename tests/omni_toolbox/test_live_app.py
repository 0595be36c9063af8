"""``omni-toolbox app`` without a browser: the page's design is tune's, its fields, the server.

The browser test is ``test_live_app_browser.py``. Here: the numbers the page shows come
from the same design as ``omni-toolbox tune --json`` (run as a process, the oracle),
the page's command designs exactly what it shows, typed fields are checked with a
message naming the field, and the server binds 127.0.0.1 only, prints its address,
stops within 2 s on SIGINT and SIGTERM with one line and 130 or 143, and leaves no
worker process behind.
"""

from __future__ import annotations

import importlib.util
import json
import math
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from click.testing import CliRunner

pytest.importorskip("bokeh", reason="the live page needs Bokeh (the app extra)")

from omni_toolbox.app.cli import cli
from omni_toolbox.app.live import engine
from omni_toolbox.app.live.browser import RunningApp
from omni_toolbox.app.live.inputs import FieldError, LiveInputs, parse_box, parse_voltage
from omni_toolbox.exceptions import OmniToolboxError
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec

BOX = {
    "mass": "0.2",
    "inertia": "0.2",
    "torque_constant": "0.1",
    "armature_resistance": "0.2",
    "wheel_radius": "0.05",
    "force": "2",
    "torque": "0.2",
}


def _inputs(**changes: object) -> LiveInputs:
    base = LiveInputs(robot=RobotParams.default(), uncertainty=UncertaintySpec.default())
    return base.replace(**changes)


def _tune_json(arguments: list[str]) -> dict[str, object]:
    result = subprocess.run(
        [sys.executable, "-m", "omni_toolbox", "tune", *arguments, "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)  # type: ignore[no-any-return]


def _same(page: object, oracle: object, path: str = "") -> None:
    """Every number of ``page`` equals ``oracle``'s (to 1e-12 relative), key by key."""
    if isinstance(oracle, dict):
        assert isinstance(page, dict), path
        assert set(page) == set(oracle), path
        for key in oracle:
            _same(page[key], oracle[key], f"{path}.{key}")
    elif isinstance(oracle, list):
        assert isinstance(page, list | tuple) and len(page) == len(oracle), path
        for i, (a, b) in enumerate(zip(page, oracle, strict=True)):
            _same(a, b, f"{path}[{i}]")
    elif isinstance(oracle, float) and not isinstance(page, str):
        assert page is not None and math.isclose(float(page), oracle, rel_tol=1e-12), path  # type: ignore[arg-type]
    elif oracle is None:
        assert page is None or not math.isfinite(float(page)), path  # type: ignore[arg-type]
    else:
        assert page == oracle, path


@pytest.mark.slow
def test_the_page_design_is_tune_json_for_its_command() -> None:
    # Grid level 8 of tune --fastest: omega_n 2 * 1.1^8 = 4.287, rounded to 4 digits.
    inputs = _inputs(level=8, scenarios=("line",))
    assert inputs.command() == (
        "omni-toolbox tune --omega-n 4.287 --zeta 1 --sample-rate 1000 --scenario line"
    )
    shown = engine.compute_design(inputs)
    assert shown.error is None and shown.data is not None
    oracle = _tune_json(inputs.tune_arguments())
    assert oracle["certified"] is True
    _same(json.loads(json.dumps(shown.data, default=float)), oracle)


@pytest.mark.slow
def test_an_uncertified_page_design_is_tune_allow_saturation() -> None:
    inputs = _inputs(level=12, form="transient", shape=5.0, sample_rate=500.0)
    shown = engine.compute_design(inputs)
    assert shown.data is not None
    oracle = _tune_json([*inputs.tune_arguments(), "--allow-saturation"])
    assert oracle["certified"] is False
    _same(json.loads(json.dumps(shown.data, default=float)), oracle)


def test_box_fields_name_the_field_and_the_value() -> None:
    assert parse_box(BOX) == UncertaintySpec.default()
    outside = r"^mass \(relative, \+-\): -0.1 is outside \[0, 1\)"
    with pytest.raises(FieldError, match=outside) as bad:
        parse_box({**BOX, "mass": "-0.1"})
    assert bad.value.field == "mass"
    with pytest.raises(FieldError, match=r"^load force \(N\): empty; expected a number$"):
        parse_box({**BOX, "force": " "})
    with pytest.raises(FieldError, match="'abc' is not a number"):
        parse_box({**BOX, "torque": "abc"})
    with pytest.raises(FieldError, match="expected a number > 0 V"):
        parse_voltage("-3")
    assert parse_voltage(" 12.5 ") == 12.5


def test_edited_box_and_voltage_appear_in_the_command() -> None:
    edited = _inputs(uncertainty=UncertaintySpec(mass=0.1), robot=RobotParams.default())
    assert edited.uncertainty_edited and not edited.robot_edited
    assert edited.command().endswith("--uncertainty uncertainty.toml")


def test_without_bokeh_the_command_says_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec

    def find_spec(name: str, *args: object) -> object:
        return None if name == "bokeh" else real(name, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    result = CliRunner().invoke(cli, ["app", "--no-browser"])
    assert result.exit_code == 2
    assert result.stderr == (
        'error: omni-toolbox app needs Bokeh: python -m pip install "omni-toolbox[app]" '
        '(or -e ".[app]" in a checkout)\n'
    )


def _listening(port: int) -> set[str]:
    """Local addresses listening on ``port`` (/proc/net/tcp and tcp6), as hex strings."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hexport = local.split(":")
            if state == "0A" and int(hexport, 16) == port:
                found.add(address)
    return found


def _alive(pids: list[int]) -> list[str]:
    """The command lines of those of ``pids`` still running (not zombies)."""
    alive = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
            command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (FileNotFoundError, ProcessLookupError):
            continue
        if state != "Z":
            alive.append(f"{pid} {command}")
    return alive


def _children(pid: int) -> list[int]:
    children = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(p) for p in children.read_text().split()] if children.exists() else []


def test_server_prints_its_address_and_binds_localhost_only(tmp_path: Path) -> None:
    with RunningApp(cwd=tmp_path) as app:
        assert app.first_line == f"live design page on {app.url} (Ctrl-C stops it)"
        assert _listening(app.port) == {"0100007F"}
        with urllib.request.urlopen(app.url, timeout=20) as response:
            assert "omni-toolbox: live design" in response.read().decode()
        status, stderr, seconds = app.stop(signal.SIGTERM)
    assert (status, stderr) == (143, "error: interrupted by SIGTERM; nothing more was written\n")
    assert seconds < 2.0
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_server_binds_localhost_and_stops_on_a_signal(tmp_path: Path, number: int) -> None:
    scratch = tmp_path / "tmp"  # the server's and its workers' temporary files
    scratch.mkdir()
    work = tmp_path / "work"
    work.mkdir()
    with RunningApp(cwd=work, environment={"TMPDIR": str(scratch)}) as app:
        assert app.first_line == f"live design page on {app.url} (Ctrl-C stops it)"
        assert app.url.startswith("http://127.0.0.1:")
        assert _listening(app.port) == {"0100007F"}  # 127.0.0.1 alone, no IPv6, no 0.0.0.0
        with urllib.request.urlopen(app.url, timeout=20) as response:  # a session: workers
            assert response.status == 200
            assert "omni-toolbox: live design" in response.read().decode()
        deadline = time.monotonic() + 20
        while len(_children(app.process.pid)) < 3 and time.monotonic() < deadline:
            time.sleep(0.1)
        workers = _children(app.process.pid)
        assert workers  # the design and slow lanes (and the resource tracker)
        # Stop while the firmware of the first design is built in a temporary folder.
        deadline = time.monotonic() + 60
        while not list(scratch.glob("omni-live-*")) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert list(scratch.glob("omni-live-*"))
        status, stderr, seconds = app.stop(number)
    name = signal.Signals(number).name
    assert status == 128 + number
    assert stderr == f"error: interrupted by {name}; nothing more was written\n"
    assert seconds < 2.0
    deadline = time.monotonic() + 3.0  # the resource tracker exits once its pipe closes
    while _alive(workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _alive(workers) == []
    assert list(work.iterdir()) == []
    assert list(scratch.iterdir()) == []


@pytest.mark.slow
def test_a_taken_port_is_one_line(tmp_path: Path) -> None:
    with RunningApp(cwd=tmp_path) as app:
        result = subprocess.run(
            [sys.executable, "-m", "omni_toolbox", "app", "--no-browser", "--port", str(app.port)],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        app.stop()
    assert result.returncode == 2
    assert result.stderr.startswith(f"error: --port {app.port}: ")
    assert result.stderr.count("\n") == 1


@pytest.mark.slow
def test_the_fix_and_fastest_are_what_tune_finds(tmp_path: Path) -> None:
    # omega_n 5.187 (level 10) saturates wheel 3 on the default robot and box; tune's
    # refusal names the command that certifies, and the page's fix designs that command.
    inputs = _inputs(level=10)
    refused = subprocess.run(
        [sys.executable, "-m", "omni_toolbox", "tune", *inputs.tune_arguments()],
        capture_output=True,
        text=True,
        check=False,
    )
    assert refused.returncode == 2
    fix = engine.compute_fix(inputs)
    assert fix.inputs is not None
    if fix.inputs.start == "shaped":
        assert "the same command with --start shaped certifies" in refused.stderr
    else:
        given = " ".join(fix.inputs.spec_arguments())
        assert f"the same command with {given} certifies" in refused.stderr
    assert engine.compute_design(fix.inputs).design.certificate.certified
    found = engine.compute_fastest(inputs)
    oracle = _tune_json(["--fastest", "--zeta", "1"])
    assert found.level is not None
    speed = oracle["spec"]["omega_n"]  # type: ignore[index]
    assert math.isclose(2.0 * 1.1**found.level, speed, rel_tol=1e-12)


@pytest.mark.slow
def test_saves_follow_the_output_rules(tmp_path: Path) -> None:
    from omni_toolbox.app.live import saving
    from omni_toolbox.exceptions import OutputConflictError

    inputs = _inputs(level=8, uncertainty=UncertaintySpec(mass=0.1))
    design = engine.compute_design(inputs).design
    folder = tmp_path / "saved"
    line = saving.save_gains(folder, inputs, design, None)
    assert line == f"wrote {folder / 'gains.toml'}, {folder / 'uncertainty.toml'}"
    # The command the page shows, run with the saved box, writes the same gains file.
    out = tmp_path / "tune.toml"
    arguments = inputs.tune_arguments(uncertainty_file=str(folder / "uncertainty.toml"))
    written = subprocess.run(
        [sys.executable, "-m", "omni_toolbox", "tune", *arguments, "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert written.returncode == 0, written.stderr
    assert (folder / "gains.toml").read_bytes() == out.read_bytes()

    line = saving.save_export(folder, inputs, design, None)
    assert line == f"wrote the C export omni_ismc to {folder / 'export'}"
    manifest = json.loads((folder / "export" / "omni-toolbox-manifest.json").read_text())
    assert "omni_ismc.c" in json.dumps(manifest)
    (folder / "export" / "omni_ismc.c").write_text("/* mine */\n")
    with pytest.raises(OutputConflictError, match=r"omni_ismc\.c"):
        saving.save_export(folder, inputs, design, None)
    assert (folder / "export" / "omni_ismc.c").read_text() == "/* mine */\n"
    with pytest.raises(OmniToolboxError, match="choose scenario 'line and circle'"):
        saving.save_report(folder, inputs.replace(scenarios=("line",)), None)


def test_gains_file_sets_the_first_design(tmp_path: Path) -> None:
    from omni_toolbox.app.cli.app import _from_gains

    inputs = _inputs(level=7, shape=0.9, sample_rate=500.0, scenarios=("circle",))
    design = engine.compute_design(inputs.replace(uncertainty=UncertaintySpec(force=1.0))).design
    path = tmp_path / "gains.toml"
    design.gains.to_toml(path)
    started = _from_gains(_inputs(), path, True)
    assert (started.level, started.shape, started.sample_rate) == (7, 0.9, 500.0)
    assert started.scenarios == ("circle",) and started.start == "step"
    assert started.uncertainty == UncertaintySpec(force=1.0)
    assert started.command() == (
        "omni-toolbox tune --omega-n 3.897 --zeta 0.9 --sample-rate 500 --scenario circle "
        "--uncertainty uncertainty.toml"
    )
