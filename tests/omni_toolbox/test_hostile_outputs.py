"""Hostile outputs, table-driven: every command that writes, aimed at the user's own files.

Each case builds a folder (inputs, links, hard links, FIFOs), runs one command
line and asserts: exit status 2; one line on stderr, ``error: ...``, naming
the option as typed; no traceback; and that nothing in the folder changed: the
SHA-256 and inode of every regular file, the target of every symbolic link, the
kind of everything else (a FIFO is never opened, here or by the command), and
that nothing was added. A case that would block (a FIFO opened) fails by an
alarm instead of hanging.

Then the folder commands as wholes (``app.manifest``): stale files of an
earlier export removed and the user's kept, hard-linked copies of old output
untouched, a locked folder, two exports into one folder at once, and an export
and a design interrupted while they work leaving the old output whole.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import signal
import stat
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.app.cli import cli
from omni_toolbox.app.manifest import MANIFEST_NAME, STAGING_PREFIX, export_file_names
from omni_toolbox.gains import Gains

REPO = Path(__file__).resolve().parents[2]
ROBOT_TOML = (REPO / "examples" / "default_robot.toml").read_text()
PROFILE = "t,u_1,u_2,u_3\n" + "".join(f"{k / 1000:.3f},1,-1,0.5\n" for k in range(2001))


def _gains_toml() -> str:
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "g.toml"
        Gains.default().to_toml(path)
        return path.read_text()


GAINS_TOML = _gains_toml()


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# -- setting up a case's folder ----------------------------------------------------------------


def _write(name: str, text: str) -> Callable[[Path], None]:
    def make(root: Path) -> None:
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)

    return make


def _symlink(name: str, target: str) -> Callable[[Path], None]:
    return lambda root: (root / name).symlink_to(target)


def _hardlink(name: str, existing: str) -> Callable[[Path], None]:
    return lambda root: os.link(root / existing, root / name)


def _fifo(name: str) -> Callable[[Path], None]:
    def make(root: Path) -> None:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        os.mkfifo(root / name)

    return make


def _folder(name: str) -> Callable[[Path], None]:
    return lambda root: (root / name).mkdir(parents=True, exist_ok=True)


def _manifest(folder: str, owners: dict[str, str]) -> Callable[[Path], None]:
    """A manifest in ``folder`` listing its files ``owners`` (name -> command) as written."""

    def make(root: Path) -> None:
        files = {name: _sha((root / folder / name).read_bytes()) for name in owners}
        data = {"generator": "omni-toolbox", "files": files, "owners": owners}
        (root / folder / MANIFEST_NAME).write_text(json.dumps(data))

    return make


ROBOT = _write("r.toml", ROBOT_TOML)
EXCITATION = _write("ex.csv", PROFILE)


@dataclass(frozen=True)
class Case:
    """One command line aimed at the user's files (module docstring)."""

    id: str
    args: tuple[str, ...]
    names: str
    """Text the error line must contain: the option as typed, with its value."""
    setup: tuple[Callable[[Path], None], ...] = field(default_factory=tuple)


EXCITE = ("excite", "--duration", "2")
CASES: list[Case] = [
    # -- excite --out -------------------------------------------------------------------------
    Case("excite-out-robot", (*EXCITE, "--robot", "r.toml", "--out", "r.toml"), "--out r.toml",
         (ROBOT,)),
    Case("excite-out-robot-force",
         (*EXCITE, "--robot", "r.toml", "--out", "r.toml", "--force"), "--out r.toml", (ROBOT,)),
    Case("excite-out-robot-spelled", (*EXCITE, "--robot", "r.toml", "--out", "./sub/../r.toml"),
         "--out sub/../r.toml", (ROBOT, _folder("sub"))),
    Case("excite-out-hardlink-robot", (*EXCITE, "--robot", "r.toml", "--out", "h.csv"),
         "--out h.csv", (ROBOT, _hardlink("h.csv", "r.toml"))),
    Case("excite-out-symlink-robot", (*EXCITE, "--robot", "r.toml", "--out", "s.csv"),
         "--out s.csv", (ROBOT, _symlink("s.csv", "r.toml"))),
    Case("excite-out-symlink", (*EXCITE, "--out", "s.csv"), "--out s.csv: is a symbolic link",
         (EXCITATION, _symlink("s.csv", "ex.csv"))),
    Case("excite-out-dangling-link", (*EXCITE, "--out", "s.csv"), "--out s.csv",
         (_symlink("s.csv", "nowhere.csv"),)),
    Case("excite-out-dev-null", (*EXCITE, "--out", "/dev/null"), "--out /dev/null"),
    Case("excite-out-dev-full", (*EXCITE, "--out", "/dev/full"), "--out /dev/full"),
    Case("excite-out-fifo", (*EXCITE, "--out", "f.csv"), "--out f.csv", (_fifo("f.csv"),)),
    Case("excite-out-other-kind", (*EXCITE, "--out", "notes.md"), "--out notes.md",
         (_write("notes.md", "# mine\n"),)),
    Case("excite-out-toml", (*EXCITE, "--out", "g.toml"), "--out g.toml",
         (_write("g.toml", GAINS_TOML),)),
    Case("excite-out-no-folder", (*EXCITE, "--out", "nope/x.csv"), "--out nope/x.csv"),
    Case("excite-out-dir", (*EXCITE, "--out", "sub"), "--out", (_folder("sub"),)),
    Case("excite-duration-huge", ("excite", "--duration", "1e6", "--out", "x.csv"),
         "--duration 1e+06 s"),
    Case("excite-samples-huge",
         ("excite", "--duration", "1000", "--sample-rate", "2000", "--out", "x.csv"),
         "--duration 1000 s at --sample-rate 2000 Hz"),
    # -- play --out and its inputs ------------------------------------------------------------
    Case("play-out-profile", ("play", "ex.csv", "--out", "ex.csv"), "--out ex.csv",
         (EXCITATION,)),
    Case("play-out-profile-force", ("play", "ex.csv", "--out", "ex.csv", "--force"),
         "--out ex.csv", (EXCITATION,)),
    Case("play-out-plant-robot", ("play", "ex.csv", "--plant-robot", "r.toml", "--out", "r.toml"),
         "--out r.toml", (EXCITATION, ROBOT)),
    Case("play-out-plant-robot-force",
         ("play", "ex.csv", "--plant-robot", "r.toml", "--out", "r.toml", "--force"),
         "--out r.toml", (EXCITATION, ROBOT)),
    Case("play-out-hardlink-profile", ("play", "ex.csv", "--out", "log.csv"), "--out log.csv",
         (EXCITATION, _hardlink("log.csv", "ex.csv"))),
    Case("play-out-symlink-profile", ("play", "ex.csv", "--out", "log.csv", "--force"),
         "--out log.csv", (EXCITATION, _symlink("log.csv", "ex.csv"))),
    Case("play-profile-symlink-out", ("play", "p.csv", "--out", "ex.csv"), "--out ex.csv",
         (EXCITATION, _symlink("p.csv", "ex.csv"))),
    Case("play-out-dev-null", ("play", "ex.csv", "--out", "/dev/null"), "--out /dev/null",
         (EXCITATION,)),
    Case("play-out-fifo", ("play", "ex.csv", "--out", "f.csv"), "--out f.csv",
         (EXCITATION, _fifo("f.csv"))),
    Case("play-out-other-kind", ("play", "ex.csv", "--out", "r.toml"), "--out r.toml",
         (EXCITATION, ROBOT)),
    Case("play-out-symlink-other", ("play", "ex.csv", "--out", "s.csv", "--force"),
         "--out s.csv: is a symbolic link", (EXCITATION, ROBOT, _symlink("s.csv", "r.toml"))),
    # Read through InputFile: "<path>: profile is not a regular file: ... (PROFILE)".
    Case("play-profile-fifo", ("play", "f.csv", "--out", "log.csv"), "f.csv: profile is not a",
         (_fifo("f.csv"),)),
    Case("play-profile-device", ("play", "/dev/null", "--out", "log.csv"),
         "/dev/null: profile is not a regular file"),
    # -- export --out: inputs inside the folder, never replaced, --force or not --------------
    Case("export-robot-is-makefile", ("export", "--robot", "fw/Makefile", "--out", "fw",
         "--force"), "--out fw", (_write("fw/Makefile", ROBOT_TOML),)),
    Case("export-robot-is-makefile-fixed", ("export", "--real", "fixed", "--robot",
         "fw/Makefile", "--out", "fw", "--force"), "--out fw",
         (_write("fw/Makefile", ROBOT_TOML),)),
    Case("export-gains-is-header", ("export", "--gains", "fw/omni_pid.h", "--controller", "pid",
         "--out", "fw", "--force"), "--out fw", (_write("fw/omni_pid.h", GAINS_TOML),)),
    Case("export-robot-hardlink-in-folder", ("export", "--robot", "r.toml", "--out", "fw",
         "--force"), "--out fw", (ROBOT, _folder("fw"), _hardlink("fw/CMakeLists.txt", "r.toml"))),
    Case("export-robot-symlinked-in-folder", ("export", "--robot", "fw/Makefile", "--out", "fw",
         "--force"), "--out fw", (ROBOT, _folder("fw"), _symlink("fw/Makefile", "../r.toml"))),
    Case("export-gains-is-stale-output", ("export", "--gains", "fw/g.toml", "--out", "fw"),
         "--out fw", (_write("fw/g.toml", GAINS_TOML), _manifest("fw", {"g.toml": "export"}))),
    Case("export-manifest-fifo", ("export", "--out", "fw"), "--out fw",
         (_fifo(f"fw/{MANIFEST_NAME}"),)),
    Case("export-manifest-fifo-force", ("export", "--out", "fw", "--force"), "--out fw",
         (_fifo(f"fw/{MANIFEST_NAME}"),)),
    Case("export-manifest-symlink", ("export", "--out", "fw", "--force"), "--out fw",
         (_write("m.json", "{}"), _folder("fw"), _symlink(f"fw/{MANIFEST_NAME}", "../m.json"))),
    Case("export-target-fifo", ("export", "--out", "fw", "--force"), "--out fw",
         (_fifo("fw/Makefile"),)),
    Case("export-target-dir", ("export", "--out", "fw", "--force"), "--out fw",
         (_folder("fw/omni_ismc.h"),)),
    Case("export-example-is-file", ("export", "--out", "fw", "--force"), "--out fw",
         (_write("fw/example", "mine\n"),)),
    Case("export-example-is-link", ("export", "--out", "fw", "--force"), "--out fw",
         (_folder("elsewhere"), _folder("fw"), _symlink("fw/example", "../elsewhere"))),
    Case("export-out-is-fifo", ("export", "--out", "f"), "--out", (_fifo("f"),)),
    Case("export-out-dangling-link", ("export", "--out", "fw"), "--out fw",
         (_symlink("fw", "nowhere"),)),
    # -- design and robustness --out ---------------------------------------------------------
    Case("design-robot-in-folder", ("design", "--robot", "out/gains.toml", "--out", "out",
         "--force"), "--out out", (_write("out/gains.toml", ROBOT_TOML),)),
    Case("design-manifest-fifo", ("design", "--out", "out"), "--out out",
         (_fifo(f"out/{MANIFEST_NAME}"),)),
    Case("robustness-robot-in-folder", ("robustness", "--samples", "2", "--robot",
         "rb/robustness.json", "--out", "rb", "--force"), "--out rb",
         (_write("rb/robustness.json", ROBOT_TOML),)),
    Case("robustness-manifest-fifo", ("robustness", "--samples", "2", "--out", "rb", "--force"),
         "--out rb", (_fifo(f"rb/{MANIFEST_NAME}"),)),
]  # fmt: skip


def _snapshot(root: Path) -> dict[str, tuple[object, ...]]:
    """Everything under ``root``, never opening anything but regular files."""
    found: dict[str, tuple[object, ...]] = {}
    for folder, folders, files in os.walk(root, followlinks=False):
        for name in [*folders, *files]:
            path = Path(folder) / name
            info = path.lstat()
            key = str(path.relative_to(root))
            if stat.S_ISLNK(info.st_mode):
                found[key] = ("link", os.readlink(path))
            elif stat.S_ISREG(info.st_mode):
                found[key] = ("file", _sha(path.read_bytes()), info.st_ino, info.st_nlink)
            elif stat.S_ISDIR(info.st_mode):
                found[key] = ("folder",)
            else:
                found[key] = ("other", stat.S_IFMT(info.st_mode))
    return found


class _Blocked(BaseException):
    """Not an ``OSError`` (nor an ``Exception``): no handler of the command can take it."""


@contextlib.contextmanager
def _deadline(seconds: int) -> Iterator[None]:
    """A blocked open (a FIFO) fails the test instead of hanging it."""

    def expire(number: int, frame: object) -> None:
        raise _Blocked(f"still running after {seconds} s (blocked on a FIFO?)")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def test_the_table_covers_every_command_that_writes() -> None:
    assert len(CASES) >= 40
    assert len({case.id for case in CASES}) == len(CASES)
    assert {case.args[0] for case in CASES} >= {"excite", "play", "export", "design", "robustness"}


@pytest.mark.parametrize("case", [pytest.param(case, id=case.id) for case in CASES])
def test_an_output_aimed_at_the_users_files_is_refused(
    case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    for make in case.setup:
        make(tmp_path)
    before = _snapshot(tmp_path)
    with _deadline(30):
        result = CliRunner().invoke(cli, list(case.args))
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2, (result.stdout, result.stderr, result.exception)
    assert isinstance(result.exception, SystemExit | None), repr(result.exception)
    assert "Traceback" not in result.output
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: "), lines[0]
    assert case.names in lines[0], lines[0]
    assert _snapshot(tmp_path) == before, "a file was changed, replaced or left behind"


# -- folders as wholes ---------------------------------------------------------------------


def _export(*args: str) -> None:
    result = CliRunner().invoke(cli, ["export", *args])
    assert result.exit_code == 0, result.stderr


def _listing(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if not p.is_dir()}


def test_an_export_replaces_its_own_earlier_output_and_keeps_the_users_files(
    tmp_path: Path,
) -> None:
    out = tmp_path / "fw"
    _export("--out", str(out))
    (out / "notes.txt").write_text("mine\n")
    copy = tmp_path / "copy.c"
    os.link(out / "omni_ismc.c", copy)  # a hard-linked copy of an old output
    old_source = copy.read_bytes()
    _export("--out", str(out), "--controller", "pid", "--real", "float")
    pid = set(export_file_names("omni", "pid"))
    assert _listing(out) == pid | {MANIFEST_NAME, "notes.txt"}  # no stale omni_ismc.*
    assert (out / "notes.txt").read_text() == "mine\n"
    assert copy.read_bytes() == old_source  # not rewritten through the link
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest["files"] == {name: _sha((out / name).read_bytes()) for name in pid}
    assert set(manifest["owners"].values()) == {"export"}
    # The fixed export writes three files: the double export's other two go.
    _export("--out", str(out), "--real", "fixed", "--controller", "pid")
    assert _listing(out) == {"omni_pid.h", "omni_pid.c", "Makefile", MANIFEST_NAME, "notes.txt"}
    assert not (out / "example").exists()


def test_an_edited_stale_file_is_kept(tmp_path: Path) -> None:
    out = tmp_path / "fw"
    _export("--out", str(out))
    (out / "omni_ismc.h").write_text("/* edited */\n")
    _export("--out", str(out), "--controller", "pid")
    assert (out / "omni_ismc.h").read_text() == "/* edited */\n"
    assert "omni_ismc.h" not in json.loads((out / MANIFEST_NAME).read_text())["files"]


def test_another_commands_output_is_not_stale(tmp_path: Path) -> None:
    out = tmp_path / "fw"
    (out).mkdir()
    (out / "robustness.json").write_text("{}\n")
    data = {
        "generator": "omni-toolbox",
        "files": {"robustness.json": _sha(b"{}\n")},
        "owners": {"robustness.json": "robustness"},
    }
    (out / MANIFEST_NAME).write_text(json.dumps(data))
    _export("--out", str(out))
    assert (out / "robustness.json").read_text() == "{}\n"
    owners = json.loads((out / MANIFEST_NAME).read_text())["owners"]
    assert owners["robustness.json"] == "robustness" and owners["Makefile"] == "export"


@pytest.mark.parametrize(
    "args",
    [
        ("export", "--controller", "pid"),
        ("design",),
        ("robustness", "--samples", "2"),
    ],
    ids=["export", "design", "robustness"],
)
def test_a_locked_folder_is_refused_with_one_line(args: tuple[str, ...], tmp_path: Path) -> None:
    out = tmp_path / "fw"
    _export("--out", str(out))
    before = _snapshot(tmp_path)
    handle = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)  # as another run holds it
        started = time.monotonic()
        result = CliRunner().invoke(cli, [*args, "--out", str(out), "--force"])
        seconds = time.monotonic() - started
    finally:
        os.close(handle)
    assert result.exit_code == 2, result.output
    assert result.stderr.count("\n") == 1, result.stderr
    assert result.stderr.startswith(f"error: --out {out}: another omni-toolbox run is writing")
    assert seconds < 10  # refused before the work
    assert _snapshot(tmp_path) == before


def _command(*args: str) -> list[str]:
    return [sys.executable, "-m", "omni_toolbox", *args]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO)}


def _whole(out: Path) -> str:
    """Which one export the folder holds, whole (else the assertion fails)."""
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    files = manifest["files"]
    assert "previous" not in manifest
    assert _listing(out) == set(files) | {MANIFEST_NAME}
    assert all(_sha((out / name).read_bytes()) == digest for name, digest in files.items())
    layouts = {
        "ismc": export_file_names("omni", "ismc"),
        "pid": export_file_names("omni", "pid"),
        "pid fixed": ("omni_pid.h", "omni_pid.c", "Makefile"),
    }
    kinds = [kind for kind, names in layouts.items() if set(files) == set(names)]
    assert len(kinds) == 1, sorted(files)
    return kinds[0]


@pytest.mark.slow
def test_two_exports_into_one_folder_at_once(tmp_path: Path) -> None:
    out = tmp_path / "fw"
    runs = [
        subprocess.Popen(
            _command("export", "--out", str(out), "--controller", kind),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=_env(),
        )
        for kind in ("ismc", "pid")
    ]
    results = [(run.wait(timeout=120), run.communicate()[1].decode()) for run in runs]
    for status, error in results:
        assert status in (0, 2), error
        if status == 2:
            assert error.count("\n") == 1 and "another omni-toolbox run is writing" in error
    assert any(status == 0 for status, _ in results)
    _whole(out)


@pytest.mark.slow
def test_an_interrupted_export_leaves_the_old_output_whole(tmp_path: Path) -> None:
    out = tmp_path / "fw"
    _export("--out", str(out))
    before = _snapshot(tmp_path)
    # The fixed-point export measures its accuracy for a second or more: time to stop it.
    run = subprocess.Popen(
        _command("export", "--out", str(out), "--controller", "pid", "--real", "fixed"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=_env(),
    )
    deadline = time.monotonic() + 60
    while not any(p.name.startswith(STAGING_PREFIX) for p in out.iterdir()):
        assert run.poll() is None, "the export ended before it could be interrupted"
        assert time.monotonic() < deadline
        time.sleep(0.002)
    run.send_signal(signal.SIGTERM)
    status = run.wait(timeout=30)
    error = run.communicate()[1].decode()
    assert status == 128 + signal.SIGTERM, error
    assert error.count("\n") == 1 and error.startswith("error: interrupted by SIGTERM")
    if _whole(out) == "pid fixed":  # the signal came after the work, during the renames or after
        pytest.skip("the export had finished its work before the signal")
    assert _snapshot(tmp_path) == before  # the old output whole, no temporary folder left


@pytest.mark.slow
def test_an_interrupted_design_leaves_the_old_output_whole(tmp_path: Path) -> None:
    # An earlier design's output, as its manifest records it (a whole run takes minutes).
    out = tmp_path / "out"
    out.mkdir()
    (out / "gains.toml").write_text(GAINS_TOML)
    (out / "report.md").write_text("# the old report\n")
    files = {name: _sha((out / name).read_bytes()) for name in ("gains.toml", "report.md")}
    (out / MANIFEST_NAME).write_text(json.dumps({"generator": "omni-toolbox", "files": files}))
    before = _snapshot(tmp_path)
    run = subprocess.Popen(
        _command("design", "--out", str(out)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=_env(),
    )
    deadline = time.monotonic() + 120
    # Stop it once the new gains are written (into the temporary folder), before the report.
    while not list(out.glob(f"{STAGING_PREFIX}*/gains.toml")):
        assert run.poll() is None, run.communicate()[1].decode()
        assert time.monotonic() < deadline
        time.sleep(0.01)
    run.send_signal(signal.SIGTERM)
    status = run.wait(timeout=30)
    error = run.communicate()[1].decode()
    assert status == 128 + signal.SIGTERM, error
    assert error.strip().splitlines()[-1].startswith("error: interrupted by SIGTERM")
    assert _snapshot(tmp_path) == before  # old gains beside the old report; nothing left over
