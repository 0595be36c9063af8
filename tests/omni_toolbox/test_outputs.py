"""The output rules of the application (``app.outputs``, ``app.manifest``), one by one."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from omni_toolbox.app.manifest import MANIFEST_NAME, OutputFolder
from omni_toolbox.app.outputs import (
    atomic_write,
    atomic_write_many,
    check_file_output,
    check_paths_distinct,
    sha256_of,
    to_json,
)
from omni_toolbox.exceptions import OutputConflictError, OutputPathError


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
