"""The output rules of the application (``app.outputs``, ``app.manifest``), one by one."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest

from omni_toolbox.app.manifest import MANIFEST_NAME, OutputFolder
from omni_toolbox.app.outputs import (
    atomic_write,
    atomic_write_many,
    check_file_output,
    check_outputs,
    check_paths_distinct,
    check_regular_input,
    deferred_signals,
    sha256_of,
    to_json,
)
from omni_toolbox.exceptions import InputFileError, OutputConflictError, OutputPathError


def test_an_output_may_not_be_an_input_under_any_spelling(tmp_path: Path) -> None:
    robot = tmp_path / "r.toml"
    robot.write_text("mass = 6\n")
    link = tmp_path / "hard.toml"
    os.link(robot, link)
    for spelling in (robot, tmp_path / "." / "r.toml", link):
        with pytest.raises(OutputPathError, match=r"--out .* the same file as the input --robot"):
            check_paths_distinct({"--robot": robot}, {"--out": spelling})
    check_paths_distinct({"--robot": robot, "--gains": None}, {"--out": tmp_path / "g.toml"})
    with pytest.raises(OutputPathError, match=r"--csv .* and --plot .* are the same file"):
        check_paths_distinct({}, {"--csv": tmp_path / "x.png", "--plot": tmp_path / "x.png"})


def test_single_file_outputs(tmp_path: Path) -> None:
    mine = tmp_path / "notes.md"
    mine.write_text("# mine\n")
    with pytest.raises(OutputConflictError, match=r"--out .*notes\.md: exists and is not a TOML"):
        check_file_output("--out", mine, suffixes=(".toml",), kind="TOML file")
    check_file_output("--out", mine, suffixes=(".toml",), kind="TOML file", force=True)
    check_file_output("--out", tmp_path / "new.txt", suffixes=(".toml",), kind="TOML file")
    with pytest.raises(OutputPathError, match="not a regular file"):
        check_file_output("--csv", Path("/dev/null"), suffixes=(".csv",), kind="CSV file")
    (tmp_path / "link.csv").symlink_to(mine)
    with pytest.raises(OutputPathError, match="symbolic link"):
        check_file_output("--csv", tmp_path / "link.csv", suffixes=(".csv",), kind="CSV file")


def test_atomic_writes_leave_the_old_file_or_the_new_one(tmp_path: Path) -> None:
    target = tmp_path / "a.csv"
    target.write_text("old\n")

    def broken(path: Path) -> None:
        path.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OutputPathError, match=r"--csv .*a.csv: cannot write \(No space left"):
        atomic_write(target, broken, option="--csv")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]

    def interrupted(path: Path) -> None:
        raise KeyboardInterrupt

    second = tmp_path / "b.json"
    with pytest.raises(KeyboardInterrupt):
        atomic_write_many(
            {target: lambda p: p.write_text("new\n"), second: interrupted}, option="--out"
        )
    assert target.read_text() == "old\n" and not second.exists()  # neither, not one of two
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]
    atomic_write(target, lambda p: p.write_text("new\n"), option="--csv")
    assert target.read_text() == "new\n"


def test_a_folder_takes_its_own_output_and_refuses_anything_else(tmp_path: Path) -> None:
    out = tmp_path / "deep" / "out"
    names = ("a.txt", "sub/b.txt")
    with OutputFolder.prepare("--out", out, names) as folder:
        folder.write(
            {"a.txt": lambda p: p.write_text("a"), "sub/b.txt": lambda p: p.write_text("b")}
        )
        folder.commit()
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest["files"] == {
        "a.txt": sha256_of(out / "a.txt"),
        "sub/b.txt": sha256_of(out / "sub/b.txt"),
    }
    OutputFolder.prepare("--out", out, names)  # its own, unchanged: free
    (out / "sub" / "b.txt").write_text("edited")
    with pytest.raises(OutputConflictError, match=r"would replace .*sub/b.txt"):
        OutputFolder.prepare("--out", out, names)
    OutputFolder.prepare("--out", out, names, force=True)
    (out / MANIFEST_NAME).write_text("[]")
    with pytest.raises(OutputConflictError, match="was not written by omni-toolbox"):
        OutputFolder.prepare("--out", out, ("c.txt",))


def test_a_failed_run_removes_the_folders_it_made(tmp_path: Path) -> None:
    out = tmp_path / "new" / "out"
    with pytest.raises(RuntimeError), OutputFolder.prepare("--out", out, ("x/y.txt",)):
        raise RuntimeError("the design failed")
    assert not (tmp_path / "new").exists()
    with pytest.raises(OutputPathError, match="cannot create"):
        OutputFolder.prepare("--out", Path("/proc/omni-toolbox-test"), ("a",))


def test_json_is_standard() -> None:
    text = to_json({"a": [1.0, float("nan"), float("inf")], "b": {"c": -float("inf")}})
    assert json.loads(text) == {"a": [1.0, None, None], "b": {"c": None}}


def test_a_folder_never_writes_through_a_link(tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "c").symlink_to(elsewhere)
    with pytest.raises(OutputPathError, match=r"c: is a symbolic link"):
        OutputFolder.prepare("--out", out, ("c/a.txt",))
    (out / MANIFEST_NAME).write_text(
        json.dumps({"generator": "omni-toolbox", "files": {"../x": "0" * 64, "a": "0" * 64}})
    )
    (tmp_path / "x").write_text("outside")
    with OutputFolder.prepare("--out", out, ("b.txt",)) as folder:
        folder.write({"b.txt": lambda p: p.write_text("b")})
        folder.commit()
    assert set(json.loads((out / MANIFEST_NAME).read_text())["files"]) == {"b.txt"}


def test_check_outputs_applies_every_rule_before_any_work(tmp_path: Path) -> None:
    robot = tmp_path / "r.toml"
    robot.write_text("mass = 6\n")
    logs = [tmp_path / "a.csv", tmp_path / "b.csv"]
    for log in logs:
        log.write_text("t\n")
    os.link(logs[1], tmp_path / "hard.toml")
    csv = ((".csv",), "CSV file")
    toml = ((".toml",), "TOML file")
    # An input given as one of several paths, through a hard link.
    with pytest.raises(
        OutputPathError, match=r"--out .*hard\.toml: the same file as the input LOG"
    ):
        check_outputs({"LOG": logs}, {"--out": (tmp_path / "hard.toml", *toml)}, force=True)
    with pytest.raises(OutputPathError, match=r"--out .*x\.toml and --box .*x\.toml"):
        check_outputs(
            {"--robot": robot},
            {"--out": (tmp_path / "x.toml", *toml), "--box": (tmp_path / "x.toml", *toml)},
        )
    with pytest.raises(OutputConflictError, match=r"--out .*r\.toml: exists and is not a CSV"):
        check_outputs({}, {"--out": (robot, *csv)})
    with pytest.raises(OutputPathError, match=r"--out /dev/null: not a regular file"):
        check_outputs({}, {"--out": (Path("/dev/null"), *csv)}, force=True)
    check_outputs({"--robot": None, "LOG": logs}, {"--out": (None, *csv)})
    check_outputs({"LOG": logs}, {"--out": (tmp_path / "new.csv", *csv)})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.csv", "hard.toml", "r.toml"]


def test_an_input_must_be_a_regular_file(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "f.csv")
    with pytest.raises(InputFileError, match=r"PROFILE .*f\.csv: not a regular file"):
        check_regular_input("PROFILE", tmp_path / "f.csv")
    with pytest.raises(InputFileError, match=r"PROFILE /dev/zero: not a regular file"):
        check_regular_input("PROFILE", Path("/dev/zero"))
    with pytest.raises(InputFileError, match=r"PROFILE .*: is a directory"):
        check_regular_input("PROFILE", tmp_path)
    (tmp_path / "p.csv").write_text("t\n")
    (tmp_path / "link.csv").symlink_to("p.csv")
    check_regular_input("PROFILE", tmp_path / "link.csv")  # a link to a file is read
    check_regular_input("PROFILE", tmp_path / "missing.csv")  # left to the reader


def test_signals_are_held_during_the_renames_and_delivered_after() -> None:
    with pytest.raises(KeyboardInterrupt), deferred_signals():
        signal.raise_signal(signal.SIGINT)
        reached = True  # not interrupted before the end of the block
    assert reached


def _folder_write(out: Path, names: dict[str, str], owner: str | None = "test") -> None:
    with OutputFolder.prepare("--out", out, names, owner=owner) as folder:
        folder.write(
            {name: lambda p, text=text: p.write_text(text) for name, text in names.items()}
        )
        folder.commit()


def test_an_interrupted_folder_run_leaves_the_old_output_whole(tmp_path: Path) -> None:
    out = tmp_path / "out"
    _folder_write(out, {"a.txt": "old a", "sub/b.txt": "old b"})
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def interrupted(path: Path) -> None:
        raise KeyboardInterrupt

    planned = ("a.txt", "sub/b.txt")
    with (
        pytest.raises(KeyboardInterrupt),
        OutputFolder.prepare("--out", out, planned, owner="test") as folder,
    ):
        folder.write({"a.txt": lambda p: p.write_text("new a")})
        assert folder.path != out and folder.path.parent == out  # a temporary folder
        assert (out / "a.txt").read_text() == "old a"  # nothing in place before commit
        folder.write({"sub/b.txt": interrupted})
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST_NAME, "a.txt", "sub"])


def test_a_commit_replaces_by_rename_and_removes_only_its_owners_stale_files(
    tmp_path: Path,
) -> None:
    out = tmp_path / "out"
    _folder_write(out, {"a.txt": "a1", "old/stale.txt": "s"})
    _folder_write(out, {"theirs.txt": "t"}, owner="other")
    (out / "mine.txt").write_text("user")
    os.link(out / "a.txt", tmp_path / "copy.txt")
    _folder_write(out, {"a.txt": "a2"})
    assert (out / "a.txt").read_text() == "a2"
    assert (tmp_path / "copy.txt").read_text() == "a1"  # a new inode, the copy untouched
    assert not (out / "old").exists()  # the stale file and its emptied folder are gone
    assert (out / "theirs.txt").read_text() == "t" and (out / "mine.txt").read_text() == "user"
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest["files"] == {
        "a.txt": sha256_of(out / "a.txt"),
        "theirs.txt": sha256_of(out / "theirs.txt"),
    }
    assert manifest["owners"] == {"a.txt": "test", "theirs.txt": "other"}


def test_a_run_stopped_among_its_renames_is_recognised_next_time(tmp_path: Path) -> None:
    out = tmp_path / "out"
    _folder_write(out, {"a.txt": "a1", "b.txt": "b1"})
    # The state after a kill between the renames: manifest of the new run, b still old.
    (out / "a.txt").write_text("a2")
    data = json.loads((out / MANIFEST_NAME).read_text())
    data["previous"] = dict(data["files"])
    data["files"] = {"a.txt": sha256_of(out / "a.txt"), "b.txt": "0" * 64}
    (out / MANIFEST_NAME).write_text(json.dumps(data))
    _folder_write(out, {"a.txt": "a3", "b.txt": "b3"})  # both are the toolbox's: no refusal
    assert (out / "b.txt").read_text() == "b3"
    assert "previous" not in json.loads((out / MANIFEST_NAME).read_text())


def test_a_folder_is_locked_while_a_run_writes_into_it(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with OutputFolder.prepare("--out", out, ("a.txt",)) as first:
        second = OutputFolder.prepare("--out", out, ("a.txt",))
        with pytest.raises(OutputConflictError, match="another omni-toolbox run is writing"):
            second.__enter__()
        first.write({"a.txt": lambda p: p.write_text("a")})
        first.commit()
    with second:  # free again
        second.write({"a.txt": lambda p: p.write_text("b")})
        second.commit()
    assert (out / "a.txt").read_text() == "b"
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST_NAME, "a.txt"])


def test_text_naming_the_temporary_folder_names_the_destination(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with OutputFolder.prepare("--out", out, ("report.md", "x.bin")) as folder:
        staging = folder.path
        folder.write(
            {
                "report.md": lambda p: p.write_text(f"C code in {staging / 'c'}\n"),
                "x.bin": lambda p: p.write_bytes(b"\xff" + str(staging).encode()),
            }
        )
        folder.commit()
    assert (out / "report.md").read_text() == f"C code in {out / 'c'}\n"
    assert (out / "x.bin").read_bytes() == b"\xff" + str(staging).encode()  # not text: as is
    assert folder.path == out and folder.target("report.md") == out / "report.md"
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest["files"]["report.md"] == sha256_of(out / "report.md")


def test_a_fifo_manifest_is_never_opened(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / MANIFEST_NAME)
    for force in (False, True):
        with pytest.raises(OutputPathError, match="not a regular file"):
            OutputFolder.prepare("--out", out, ("a.txt",), force=force)


def test_an_input_the_run_would_write_is_refused_even_with_force(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "Makefile").write_text("mass = 6\n")
    with pytest.raises(OutputPathError, match=r"would replace .*Makefile, the input --robot"):
        OutputFolder.prepare(
            "--out", out, ("Makefile",), force=True, inputs={"--robot": out / "Makefile"}
        )
    OutputFolder.prepare("--out", out, ("other.c",), inputs={"--robot": out / "Makefile"})


def test_paths_recorded_during_the_run_map_to_the_destination(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with OutputFolder.prepare("--out", out, ("c/a.txt",)) as folder:
        written = folder.target("c/a.txt")
        assert folder.moved(written) == written  # not yet committed
        folder.write({"c/a.txt": lambda p: p.write_text("a")})
        folder.commit()
    assert folder.moved(written) == out / "c" / "a.txt"
    assert folder.moved(tmp_path / "elsewhere") == tmp_path / "elsewhere"
