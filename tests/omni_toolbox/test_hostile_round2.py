"""Hostile input, round two (issue 24): files that hang or never end, and signals.

First a table of command lines that give a FIFO, a symbolic link to one, a
directory or a character device (``/dev/zero``, ``/dev/null``) where a command
reads a file. Each must end with exit status 2 and one ``error:`` line naming
the option as typed, no traceback, and every file that was there before
(links and the FIFO included) unchanged. Rows whose fix belongs to a command
module that still reads the path before checking it are marked
``xfail(strict=True)`` with that module named, as in ``test_hostile.py``.
``/dev/zero`` rows run in a subprocess with a memory limit (a reader that
loads it would exhaust the machine's memory); a FIFO that a command opens gets
its writer closed at once, so a reader that should not have opened it ends
instead of blocking the test.

Then the help texts (no ``%%`` where ``%`` is meant), and SIGINT and SIGTERM
while CasADi runs: ``export --verify``, ``export --real fixed --parameters
vector``, ``design`` and the other long commands must stop within 2 s with
exit 130 or 143, one line on stderr, no traceback, no ``PASSED``.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import resource
import signal
import stat
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.app.cli import cli

REPO = Path(__file__).resolve().parents[2]
ROBOT_TOML = (REPO / "examples" / "default_robot.toml").read_text()
INTERRUPTED: dict[int, str] = {
    signal.SIGINT: "error: interrupted by SIGINT; nothing more was written",
    signal.SIGTERM: "error: interrupted by SIGTERM; nothing more was written",
}
LOG_CSV = "t,u_1,u_2,u_3,phi_1,phi_2,phi_3\n0,0,0,0,0,0,0\n0.001,1,1,1,0,0,0\n"


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}


def _command(*args: str) -> list[str]:
    return [sys.executable, "-m", "omni_toolbox", *args]


# -- the folder: a FIFO, a link to it, a directory, and ordinary inputs ----------------------


def _folder(root: Path) -> None:
    """The inputs every row may name (module docstring)."""
    os.mkfifo(root / "pipe")
    (root / "link").symlink_to("pipe")
    (root / "folder").mkdir()
    (root / "r.toml").write_text(ROBOT_TOML)
    (root / "log.csv").write_text(LOG_CSV)
    (root / "profile.csv").write_text("t,u_1,u_2,u_3\n0,0,0,0\n0.001,1,1,1\n")


def _snapshot(root: Path) -> dict[str, str]:
    """Every entry under ``root``: a link's target, a FIFO's inode, a file's SHA-256."""
    seen = {}
    for path in sorted(root.rglob("*")):
        name = path.relative_to(root).as_posix()
        info = path.lstat()
        if stat.S_ISLNK(info.st_mode):
            seen[name] = f"link -> {os.readlink(path)}"
        elif stat.S_ISFIFO(info.st_mode):
            seen[name] = f"fifo {info.st_ino}"
        elif stat.S_ISDIR(info.st_mode):
            seen[name] = "folder"
        else:
            seen[name] = hashlib.sha256(path.read_bytes()).hexdigest()
    return seen


@contextlib.contextmanager
def _unblocked(fifo: Path) -> Iterator[None]:
    """While the block runs, close the writer of any reader that opens ``fifo`` (it sees EOF)."""
    done = threading.Event()

    def release() -> None:
        while not done.wait(0.05):
            try:
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
            except OSError as error:  # ENXIO: no reader, which is how it should stay
                if error.errno != errno.ENXIO:
                    return

    thread = threading.Thread(target=release, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


@dataclass(frozen=True)
class Row:
    """One command line of the table: what it must name, and whose fix it waits for."""

    id: str
    args: tuple[str, ...]
    names: tuple[str, ...]
    """Texts the one error line must hold: the path and the option as typed."""
    fixed_in: str | None = None


def _rows() -> list[Row]:
    rows = []
    readers = [
        ("robot", ("robot",), "--robot"),
        ("simulate-robot", ("simulate", "--scenario", "line"), "--robot"),
        ("simulate-plant", ("simulate", "--scenario", "line"), "--plant-robot"),
        ("simulate-gains", ("simulate", "--scenario", "line"), "--gains"),
        ("tune-robot", ("tune",), "--robot"),
        ("tune-uncertainty", ("tune",), "--uncertainty"),
        ("export-robot", ("export", "--out", "c"), "--robot"),
        ("export-gains", ("export", "--out", "c"), "--gains"),
        ("design-robot", ("design", "--out", "o"), "--robot"),
        ("design-uncertainty", ("design", "--out", "o"), "--uncertainty"),
        ("robustness-gains", ("robustness", "--samples", "2"), "--gains"),
        ("robustness-uncertainty", ("robustness", "--samples", "2"), "--uncertainty"),
        ("robustness-robot", ("robustness", "--samples", "2"), "--robot"),
        ("excite-robot", ("excite", "--out", "x.csv"), "--robot"),
        ("identify-robot", ("identify", "log.csv"), "--robot"),
        ("play-plant", ("play", "profile.csv", "--out", "o.csv"), "--plant-robot"),
    ]
    for name, command, option in readers:
        for path in ("pipe", "link", "folder", "/dev/null"):
            label = path.strip("/").replace("/", "-")
            names = (f"{path}: ", f"({option})")
            rows.append(Row(f"{name}-{label}", (*command, option, path), names))
    # Positional inputs and --validate, read by modules outside the shared options.
    for path in ("pipe", "link", "folder"):
        rows += [
            Row(f"identify-log-{path}", ("identify", path), (f"{path}: ", "(LOGS")),
            Row(
                f"identify-validate-{path}",
                ("identify", "log.csv", "--validate", path),
                (f"{path}: ", "(--validate)"),
            ),
            Row(
                f"play-profile-{path}",
                ("play", path, "--out", "o.csv"),
                (f"{path}: ", "(PROFILE)"),
            ),
        ]
    return rows


ROWS = _rows()


def _params() -> list[object]:
    return [
        pytest.param(
            row,
            id=row.id,
            marks=[pytest.mark.xfail(strict=True, reason=row.fixed_in)] if row.fixed_in else [],
        )
        for row in ROWS
    ]


def _one_error_line(status: int, stderr: str, names: tuple[str, ...]) -> None:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert status == 2, stderr
    assert "Traceback" not in stderr
    assert len(lines) == 1, stderr
    assert lines[0].startswith("error: "), lines[0]
    assert all(name in lines[0] for name in names), lines[0]


def test_the_table_covers_every_command_that_reads_a_file() -> None:
    commands = {row.args[0] for row in ROWS}
    assert commands == {
        "robot",
        "simulate",
        "tune",
        "export",
        "design",
        "robustness",
        "excite",
        "identify",
        "play",
    }
    assert len(ROWS) >= 60


@pytest.mark.parametrize("row", _params())
def test_a_file_that_is_no_regular_file_gets_one_line(
    row: Row, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _folder(tmp_path)
    monkeypatch.chdir(tmp_path)
    before = _snapshot(tmp_path)
    with _unblocked(tmp_path / "pipe"):
        result = CliRunner().invoke(cli, list(row.args))
    assert isinstance(result.exception, SystemExit | None), repr(result.exception)
    _one_error_line(result.exit_code, result.stderr, row.names)
    if "not a regular file" not in result.stderr:
        raise AssertionError(f"the kind of file is not named: {result.stderr}")
    assert _snapshot(tmp_path) == before, "a file was changed or left behind"


DEV_ZERO = [
    Row("robot-dev-zero", ("robot", "--robot", "/dev/zero"), ("/dev/zero: ", "(--robot)")),
    Row(
        "simulate-gains-dev-zero",
        ("simulate", "--scenario", "line", "--gains", "/dev/zero"),
        ("/dev/zero: ", "(--gains)"),
    ),
    Row(
        "tune-uncertainty-dev-zero",
        ("tune", "--uncertainty", "/dev/zero"),
        ("/dev/zero: ", "(--uncertainty)"),
    ),
    Row(
        "play-plant-dev-zero",
        ("play", "profile.csv", "--plant-robot", "/dev/zero", "--out", "o.csv"),
        ("/dev/zero: ", "(--plant-robot)"),
    ),
    Row("identify-log-dev-zero", ("identify", "/dev/zero"), ("/dev/zero: ", "(LOGS")),
    Row(
        "identify-validate-dev-zero",
        ("identify", "log.csv", "--validate", "/dev/zero"),
        ("/dev/zero: ", "(--validate)"),
    ),
    Row(
        "play-profile-dev-zero",
        ("play", "/dev/zero", "--out", "o.csv"),
        ("/dev/zero: ", "(PROFILE)"),
    ),
]


def _limit_memory() -> None:
    limit = 4 << 30  # 4 GiB of address space: enough to start, not to load /dev/zero
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


@pytest.mark.parametrize(
    "row",
    [
        pytest.param(
            row,
            id=row.id,
            # A reader that loads /dev/zero takes up to 10 s to reach the memory limit.
            marks=[pytest.mark.xfail(strict=True, reason=row.fixed_in), pytest.mark.slow]
            if row.fixed_in
            else [],
        )
        for row in DEV_ZERO
    ],
)
def test_dev_zero_gets_one_line(row: Row, tmp_path: Path) -> None:
    _folder(tmp_path)
    before = _snapshot(tmp_path)
    with _unblocked(tmp_path / "pipe"):
        result = subprocess.run(
            _command(*row.args),
            capture_output=True,
            text=True,
            env=_env(),
            cwd=tmp_path,
            timeout=120,
            preexec_fn=_limit_memory,
            check=False,
        )
    _one_error_line(result.returncode, result.stderr, row.names)
    assert "is not a regular file: it is a character device" in result.stderr
    assert _snapshot(tmp_path) == before, "a file was changed or left behind"


# -- help texts ----------------------------------------------------------------------------

COMMANDS: tuple[str, ...] = ("robot", "derive", "tune", "simulate", "export", "design")
COMMANDS += ("robustness", "excite", "play", "identify")


@pytest.mark.parametrize(
    "command",
    [pytest.param(name) for name in COMMANDS],
)
def test_help_shows_percent_signs_once(command: str) -> None:
    # click does no %-formatting: a '%%' written for argparse is shown as it is.
    result = CliRunner().invoke(cli, [command, "--help"])
    assert result.exit_code == 0, result.output
    assert "%%" not in result.output
    assert "Usage: " in result.output


# -- signals while CasADi runs -------------------------------------------------------------


def _cpu_seconds(pid: int) -> float:
    """User and system CPU time of process ``pid`` so far, from /proc."""
    with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as stream:
        fields = stream.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _mapped(pid: int, name: str) -> bool:
    """Whether a library whose path holds ``name`` is mapped into process ``pid``."""
    with open(f"/proc/{pid}/maps", encoding="ascii", errors="replace") as stream:
        return name in stream.read()


@dataclass(frozen=True)
class Interruption:
    """A long command, when to interrupt it, and with what."""

    id: str
    args: tuple[str, ...]
    signal_number: int
    ready: str
    """``"casadi"``: once CasADi's library is loaded; ``"cpu"``: after 0.8 s of CPU time
    (the interpreter and the command line's imports take about 0.3 s); other text: once
    it appears on stdout or stderr."""
    after: float = 0.0
    """Seconds to wait once ready."""


INTERRUPTIONS = [
    *(
        Interruption(
            f"export-verify-sigterm-{after}",
            ("export", "--verify"),
            signal.SIGTERM,
            "wrote omni_ismc",
            after,
        )
        for after in (0.3, 1.2, 2.2)
    ),
    *(
        Interruption(
            f"export-fixed-vector-sigint-{after}",
            ("export", "--real", "fixed", "--parameters", "vector"),
            signal.SIGINT,
            "casadi",
            after,
        )
        for after in (0.3, 1.0, 2.0)
    ),
    Interruption("design-sigint", ("design",), signal.SIGINT, "[4/", 0.5),
    Interruption("design-sigterm", ("design",), signal.SIGTERM, "[2/", 0.5),
    Interruption("derive-sigint", ("derive",), signal.SIGINT, "cpu", 0.0),
    Interruption("tune-sigterm", ("tune", "--allow-saturation"), signal.SIGTERM, "cpu", 0.5),
    Interruption(
        "simulate-sigint",
        ("simulate", "--scenario", "circle", "--duration", "3000", "--sensing", "encoder"),
        signal.SIGINT,
        "casadi",
        1.0,
    ),
    Interruption("excite-sigint", ("excite", "--duration", "20"), signal.SIGINT, "cpu", 0.5),
    # play's run after its imports is short (a compiled 20 s loop): signal it at once, not
    # in the last milliseconds, where the command has written its whole output.
    Interruption("play-sigterm", ("play", "{profile}", "--with-pose"), signal.SIGTERM, "cpu", 0.0),
    Interruption("identify-sigint", ("identify", "{log}"), signal.SIGINT, "cpu", 0.5),
]
"""Each ends with the signal; ``{profile}`` and ``{log}`` are those of :func:`logs`."""


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """A 20 s excitation profile and the log of playing it, for play and identify."""
    folder = tmp_path_factory.mktemp("logs")
    profile, log = folder / "ex.csv", folder / "log.csv"
    for args in (
        ("excite", "--duration", "20", "--out", str(profile)),
        ("play", str(profile), "--with-pose", "--out", str(log)),
    ):
        done = subprocess.run(_command(*args), capture_output=True, text=True, env=_env())
        assert done.returncode == 0, done.stderr
    return {"profile": str(profile), "log": str(log)}


def _output(path: Path) -> str:
    return path.read_text(errors="replace") if path.exists() else ""


def _wait_until_ready(process: subprocess.Popen[bytes], case: Interruption, logs: Path) -> None:
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        assert process.poll() is None, "the command ended before it could be interrupted"
        with contextlib.suppress(OSError):
            if case.ready == "casadi" and _mapped(process.pid, "libcasadi"):
                return
            if case.ready == "cpu" and _cpu_seconds(process.pid) >= 0.8:
                return
            if case.ready in _output(logs / "out") + _output(logs / "err"):
                return
        time.sleep(0.02)
    raise AssertionError(f"{case.id}: never ready")


def args_need_logs(case: Interruption) -> bool:
    """Whether ``case`` names the profile or the log of :func:`logs`."""
    return any("{" in arg for arg in case.args)


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc")
@pytest.mark.parametrize("case", INTERRUPTIONS, ids=[case.id for case in INTERRUPTIONS])
def test_a_signal_stops_the_command_within_2_s_in_one_line(
    case: Interruption, tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    inputs = request.getfixturevalue("logs") if args_need_logs(case) else {}
    args = [arg.format(**inputs) for arg in case.args]
    outputs = {"export": "c", "design": "o", "excite": "x.csv", "play": "o.csv"}
    outputs |= {"identify": "id.toml", "tune": "g.toml"}
    if args[0] in outputs:
        args += ["--out", str(work / outputs[args[0]])]
    with (tmp_path / "out").open("wb") as out, (tmp_path / "err").open("wb") as err:
        # A session of its own: Ctrl-C in a terminal reaches the whole process group
        # (the compilers too), and so does the signal here.
        process = subprocess.Popen(
            _command(*args), stdout=out, stderr=err, env=_env(), cwd=work, start_new_session=True
        )
        try:
            _wait_until_ready(process, case, tmp_path)
            time.sleep(case.after)
            assert process.poll() is None, "the command ended before it could be interrupted"
            start = time.monotonic()
            os.killpg(process.pid, case.signal_number)
            status = process.wait(timeout=30)
            elapsed = time.monotonic() - start
        finally:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
    stdout, stderr = _output(tmp_path / "out"), _output(tmp_path / "err")
    assert elapsed < 2.0, f"took {elapsed:.2f} s to stop"
    assert status == 128 + case.signal_number, (status, stderr)
    assert "Traceback" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert errors == [INTERRUPTED[case.signal_number]], stderr
    assert stderr.strip().splitlines()[-1] == INTERRUPTED[case.signal_number]
    if args[0] != "design":  # design's stderr holds its progress lines before the error
        assert len(stderr.strip().splitlines()) == 1, stderr
    assert "PASSED" not in stdout, stdout


# -- the gate itself: a library that swallows the interrupt, once or always ---------------

_SCRIPT = """
import sys, time
import click
import omni_toolbox.app.cli as app

@click.command("probe")
def probe():
    print("ready", flush=True)
    if sys.argv[1] == "stubborn":
        while True:  # a library that swallows every interrupt: only the deadline ends it
            try:
                time.sleep(1)
            except KeyboardInterrupt:
                pass
    else:
        try:
            time.sleep(30)
        except KeyboardInterrupt:
            pass  # a library that swallows the interrupt
        print("=> PASSED", flush=True)

app.cli.get_command = lambda ctx, name: probe
app.main(["probe"])
"""


@pytest.mark.parametrize(
    ("mode", "signal_number"),
    [("stubborn", signal.SIGINT), ("stubborn", signal.SIGTERM), ("swallow", signal.SIGINT)],
)
def test_the_deadline_and_a_swallowed_interrupt(
    mode: str, signal_number: int, tmp_path: Path
) -> None:
    script = tmp_path / "probe.py"
    script.write_text(_SCRIPT)
    process = subprocess.Popen(
        [sys.executable, str(script), mode],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=_env(),
        cwd=tmp_path,
    )
    try:
        assert process.stdout is not None
        assert process.stdout.readline() == b"ready\n"
        time.sleep(0.2)
        start = time.monotonic()
        process.send_signal(signal_number)
        _, stderr = process.communicate(timeout=30)
        elapsed = time.monotonic() - start
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 128 + signal_number, stderr
    assert stderr.decode().splitlines() == [INTERRUPTED[signal_number]]
    assert elapsed < 2.0, f"took {elapsed:.2f} s to stop"
    if mode == "stubborn":
        assert elapsed > 1.0  # not before the deadline: it ended the command


def test_a_profile_with_a_byte_order_mark_is_played(tmp_path: Path) -> None:
    # Spreadsheet programs write a UTF-8 BOM before the header; it is not part of 't'.
    rows = "".join(f"{k / 1000:.3f},1.0,0.5,-1.0\n" for k in range(300))
    profile = tmp_path / "bom.csv"
    profile.write_bytes(b"\xef\xbb\xbf" + ("t,u_1,u_2,u_3\n" + rows).encode())
    log = tmp_path / "log.csv"
    result = CliRunner().invoke(cli, ["play", str(profile), "--out", str(log)])
    assert result.exit_code == 0, result.stderr
    assert log.read_text().startswith("t,u_1,u_2,u_3,")
    assert len(log.read_text().splitlines()) == 301  # the header and every sample
