"""Folders a command writes into, guarded by a manifest of what the toolbox wrote there.

``export``, ``design`` and ``robustness`` write a known set of files into a
folder (:class:`OutputFolder`). The folder keeps :data:`MANIFEST_NAME`, the
relative names and SHA-256 of the files the toolbox wrote there. Into a new or
empty folder, or over their own earlier output that is unchanged since, the
commands write freely; a file the manifest does not list, or one whose content
changed since, is never overwritten: :meth:`OutputFolder.prepare` raises
:class:`~omni_toolbox.exceptions.OutputConflictError` naming it (exit status 2),
unless ``force``. Files of the folder that the command does not write are left
alone, and no file is written through a symbolic link. The rules for single
files are in :mod:`omni_toolbox.app.outputs`.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from omni_toolbox.app.outputs import (
    atomic_write,
    atomic_write_many,
    probe_folder,
    refuse_special,
    sha256_of,
)
from omni_toolbox.exceptions import OutputConflictError, OutputPathError

__all__ = ["MANIFEST_NAME", "OutputFolder", "export_file_names"]

MANIFEST_NAME = "omni-toolbox-manifest.json"
"""The manifest of a folder the toolbox writes into: relative names and SHA-256."""

_GENERATOR = "omni-toolbox"


def export_file_names(prefix: str, kind: str) -> tuple[str, ...]:
    """The files :func:`omni_toolbox.codegen.export_controller` writes, relative to its folder.

    The export's documented layout (README, C API); ``tests`` check that it
    matches what an export writes.
    """
    api = f"{prefix}_{kind}"
    return (f"{api}.h", f"{api}.c", "Makefile", "CMakeLists.txt", "example/main.c")


def _read_manifest(folder: Path) -> dict[str, str] | None:
    """Name -> SHA-256 of the folder's manifest; {} if there is none, None if it is not ours."""
    path = folder / MANIFEST_NAME
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("generator") != _GENERATOR:
        return None
    files = data.get("files")
    if not isinstance(files, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in files.items()
    ):
        return None
    # Only plain relative names inside the folder count (a manifest is a file anyone can edit).
    return {name: digest for name, digest in files.items() if _inside(name)}


def _inside(name: str) -> bool:
    path = PurePosixPath(name)
    return bool(name) and not path.is_absolute() and ".." not in path.parts


@dataclass
class OutputFolder:
    """A folder a command writes a known set of files into, guarded by the manifest.

    Create it with :meth:`prepare` before the long work; then write each file
    with :meth:`write` (atomic) or let other code write it and :meth:`record`
    it; :meth:`commit` updates the manifest. Used as a context manager, a
    failure or an interruption before :meth:`commit` removes the folders that
    :meth:`prepare` created, if they are still empty.
    """

    option: str
    path: Path
    names: tuple[str, ...]
    force: bool = False
    _known: dict[str, str] = field(default_factory=dict)
    _written: dict[str, str] = field(default_factory=dict)
    _created: list[Path] = field(default_factory=list)
    _committed: bool = False

    @classmethod
    def prepare(
        cls, option: str, path: Path, names: Iterable[str], *, force: bool = False
    ) -> OutputFolder:
        """Check every rule of the module docstring for ``names`` in ``path``; create it.

        Raises
        ------
        OutputPathError
            ``path`` is a file, cannot be created or is not writable.
        OutputConflictError
            A file to be written exists and is not the toolbox's unchanged output
            (unless ``force``); the message names it.
        """
        folder = cls(option=option, path=Path(path), names=tuple(names), force=force)
        folder._check()
        return folder

    def _check(self) -> None:
        if self.path.exists() and not self.path.is_dir():
            raise OutputPathError(f"{self.option} {self.path}: is a file; expected a folder")
        manifest = _read_manifest(self.path) if self.path.is_dir() else {}
        targets = [*self.names, MANIFEST_NAME]
        if manifest is None:
            if not self.force:
                raise OutputConflictError(
                    f"{self.option} {self.path}: {MANIFEST_NAME} there was not written by "
                    "omni-toolbox; give --force to replace it, or choose another folder"
                )
            manifest = {}
        self._known = manifest
        foreign = []
        for name in targets:
            target = self.path / name
            self._refuse_linked_folders(name)
            refuse_special(self.option, target)
            if name == MANIFEST_NAME or not target.exists():
                continue
            if manifest.get(name) != sha256_of(target):
                foreign.append(name)
        if foreign and not self.force:
            more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
            raise OutputConflictError(
                f"{self.option} {self.path}: would replace {self.path / foreign[0]}{more}, "
                "which omni-toolbox did not write there or which was changed since; "
                "give --force to replace, or choose another folder"
            )
        self._create(self.path)
        for name in self.names:
            self._create((self.path / name).parent)
        probe_folder(self.option, self.path)

    def _refuse_linked_folders(self, name: str) -> None:
        """No folder between :attr:`path` and ``name`` may be a symbolic link (writes escape)."""
        current = self.path
        for part in PurePosixPath(name).parts[:-1]:
            current = current / part
            if current.is_symlink():
                raise OutputPathError(
                    f"{self.option} {current}: is a symbolic link; the toolbox writes only "
                    "into real folders"
                )

    def _create(self, folder: Path) -> None:
        missing = []
        current = folder
        while not current.exists():
            missing.append(current)
            current = current.parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            reason = error.strerror or str(error)
            raise OutputPathError(f"{self.option} {folder}: cannot create ({reason})") from None
        self._created.extend(reversed(missing))

    def target(self, name: str) -> Path:
        """The destination of ``name`` (one of :attr:`names`)."""
        if name not in self.names:
            raise OutputPathError(f"{self.option}: {name} is not among the planned outputs")
        return self.path / name

    def write(self, writers: Mapping[str, Callable[[Path], object]]) -> None:
        """Write the named files together (:func:`atomic_write_many`) and record their hashes.

        ``writers`` maps each name (of :attr:`names`) to ``writer(temporary_path)``.
        """
        paths = {self.target(name): writer for name, writer in writers.items()}
        atomic_write_many(paths, option=self.option)
        for name in writers:
            self._written[name] = sha256_of(self.target(name))

    def record(self, names: Iterable[str]) -> None:
        """Record files that other code wrote into the folder (by their current hash)."""
        for name in names:
            self._written[name] = sha256_of(self.target(name))

    def commit(self) -> None:
        """Write the manifest: this run's files plus earlier entries still on disk unchanged."""
        entries = {
            name: digest
            for name, digest in self._known.items()
            if name not in self._written
            and (self.path / name).is_file()
            and sha256_of(self.path / name) == digest
        }
        entries.update(self._written)
        text = json.dumps(
            {"generator": _GENERATOR, "files": dict(sorted(entries.items()))}, indent=2
        )
        atomic_write(
            self.path / MANIFEST_NAME,
            lambda temporary: temporary.write_text(text + "\n", encoding="utf-8"),
            option=self.option,
        )
        self._committed = True

    def abandon(self) -> None:
        """Remove the folders :meth:`prepare` created, deepest first, where still empty."""
        for folder in reversed(self._created):
            with contextlib.suppress(OSError):
                folder.rmdir()
        self._created.clear()

    def __enter__(self) -> OutputFolder:
        return self

    def __exit__(self, kind: object, error: object, trace: object) -> None:
        if kind is not None and not self._committed:
            if self._written:
                # Files already in place are the toolbox's own: record them for the next run.
                with contextlib.suppress(OSError, OutputPathError):
                    self.commit()
            self.abandon()
