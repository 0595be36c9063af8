"""Folders a command writes into, guarded by a manifest of what the toolbox wrote there.

``export``, ``design`` and ``robustness`` write a known set of files into a
folder (:class:`OutputFolder`). The folder keeps :data:`MANIFEST_NAME`, the
relative names and SHA-256 of the files the toolbox wrote there (and which
command wrote them). The rules:

* **Checked first.** :meth:`OutputFolder.prepare` checks everything before the
  long work. Into a new or empty folder, or over the toolbox's own earlier
  output that is unchanged since, a command writes freely; a file the manifest
  does not list, or one whose content changed since, is never overwritten: it
  raises :class:`~omni_toolbox.exceptions.OutputConflictError` naming it (exit
  status 2), unless ``force``. An input of the command (its robot file, say)
  that the run would write or remove is refused whatever ``force``.
* **Whole or not at all.** Entered as a context manager, the folder is locked
  (``fcntl.flock`` on the folder itself: a second run into it refuses at once
  with :class:`~omni_toolbox.exceptions.OutputConflictError`), and every file is
  written into a fresh temporary folder ``.omni-toolbox-partial-*`` inside it
  (the same file system, so the final renames cannot fail for crossing one).
  :meth:`OutputFolder.commit` moves the files into place with ``os.replace``
  (new inodes: a hard-linked copy of an old output keeps the old content),
  removes what the same command wrote there before and does not write now
  (listed in the manifest, unchanged since), and writes the manifest last, with
  Ctrl-C and SIGTERM held for those milliseconds. An interruption or a failure
  before then leaves the old output whole and removes the temporary folder.
* **Other files are kept.** Files of the folder that the manifest does not
  list are never touched; no file is written through a symbolic link, and a
  manifest that is not a regular file (a FIFO, say) is refused without being
  opened.

The rules for single files are in :mod:`omni_toolbox.app.outputs`.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from omni_toolbox.app.outputs import (
    _flat_inputs,
    _same_file,
    atomic_write,
    atomic_write_many,
    deferred_signals,
    probe_folder,
    refuse_special,
)
from omni_toolbox.exceptions import OutputConflictError, OutputPathError

__all__ = ["MANIFEST_NAME", "STAGING_PREFIX", "OutputFolder", "export_file_names"]

MANIFEST_NAME = "omni-toolbox-manifest.json"
"""The manifest of a folder the toolbox writes into: relative names and SHA-256."""

STAGING_PREFIX = ".omni-toolbox-partial-"
"""Name prefix of the temporary folder a run writes into before its files move into place."""

_GENERATOR = "omni-toolbox"
_MANIFEST_LIMIT = 16 << 20
"""A manifest larger than this (bytes) is not one the toolbox wrote."""
_RELOCATE_LIMIT = 64 << 20
"""Text outputs up to this size (bytes) are searched for the temporary folder's name."""


def export_file_names(prefix: str, kind: str) -> tuple[str, ...]:
    """The files :func:`omni_toolbox.codegen.export_controller` writes, relative to its folder.

    The export's documented layout (README, C API); ``tests`` check that it
    matches what an export writes.
    """
    api = f"{prefix}_{kind}"
    return (f"{api}.h", f"{api}.c", "Makefile", "CMakeLists.txt", "example/main.c")


def _open_regular(path: Path) -> int | None:
    """A read descriptor of ``path`` if it is a regular file (never blocks, never follows a link).

    None if it does not exist or is something else (a FIFO, a device, a link, a folder).
    """
    try:
        info = path.lstat()
    except (FileNotFoundError, NotADirectoryError):
        return None
    if not stat.S_ISREG(info.st_mode):
        return None
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0)
    try:
        handle = os.open(path, flags | getattr(os, "O_CLOEXEC", 0))
    except OSError:
        return None
    if not stat.S_ISREG(os.fstat(handle).st_mode):  # swapped since the lstat
        os.close(handle)
        return None
    return handle


def _digest(path: Path) -> str | None:
    """SHA-256 of a regular file at ``path``; None if it is missing or not a regular file."""
    handle = _open_regular(path)
    if handle is None:
        return None
    digest = hashlib.sha256()
    with os.fdopen(handle, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@dataclass
class _Manifest:
    files: dict[str, str] = field(default_factory=dict)
    """Name -> SHA-256 of what the toolbox wrote."""
    previous: dict[str, str] = field(default_factory=dict)
    """Name -> SHA-256 of what a run was replacing when it stopped during its renames."""
    owners: dict[str, str] = field(default_factory=dict)
    """Name -> the command that wrote it (absent for manifests of earlier versions)."""

    def ours(self, name: str, digest: str | None) -> bool:
        return digest is not None and digest in (self.files.get(name), self.previous.get(name))


def _strings(value: object) -> dict[str, str] | None:
    if not isinstance(value, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in value.items()
    ):
        return None
    # Only plain relative names inside the folder count (a manifest is a file anyone can edit).
    return {name: text for name, text in value.items() if _inside(name)}


def _read_manifest(folder: Path) -> _Manifest | None:
    """The folder's manifest; empty if there is none, None if it is not the toolbox's.

    Never opens anything but a regular file, and never blocks (a FIFO of that name).
    """
    path = folder / MANIFEST_NAME
    handle = _open_regular(path)
    if handle is None:
        return _Manifest() if not os.path.lexists(path) else None
    with os.fdopen(handle, "rb") as stream:
        raw = stream.read(_MANIFEST_LIMIT + 1)
    if len(raw) > _MANIFEST_LIMIT:
        return None
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("generator") != _GENERATOR:
        return None
    files = _strings(data.get("files"))
    previous = _strings(data.get("previous", {}))
    owners = _strings(data.get("owners", {}))
    if files is None or previous is None or owners is None:
        return None
    return _Manifest(files, previous, owners)


def _inside(name: str) -> bool:
    path = PurePosixPath(name)
    return bool(name) and not path.is_absolute() and ".." not in path.parts and name != "."


def _reason(error: OSError) -> str:
    return error.strerror or str(error)


@dataclass
class OutputFolder:
    """A folder a command writes a known set of files into (module docstring).

    Create it with :meth:`prepare` before the long work and enter it (``with``):
    that locks the folder and opens a fresh temporary folder, :attr:`path`.
    Write each file with :meth:`write` (atomic) or let other code write it under
    :attr:`path` and :meth:`record` it; :meth:`commit` moves everything into
    place and updates the manifest. Leaving the ``with`` block without
    :meth:`commit` (an error, Ctrl-C) discards the temporary folder, leaves the
    old output as it was, and removes the folders :meth:`prepare` created if
    they are still empty.
    """

    option: str
    destination: Path
    names: tuple[str, ...]
    force: bool = False
    inputs: tuple[tuple[str, Path], ...] = ()
    owner: str | None = None
    _known: _Manifest = field(default_factory=_Manifest)
    _written: dict[str, str] = field(default_factory=dict)
    _created: list[Path] = field(default_factory=list)
    _staging: Path | None = None
    _staged: Path | None = None
    """The temporary folder of the run, kept after :meth:`commit` for :meth:`moved`."""
    _lock: int | None = None
    _committed: bool = False

    @property
    def path(self) -> Path:
        """Where the files go now: the temporary folder while entered, else :attr:`destination`."""
        return self.destination if self._staging is None else self._staging

    @classmethod
    def prepare(
        cls,
        option: str,
        path: Path,
        names: Iterable[str],
        *,
        force: bool = False,
        inputs: Mapping[str, Path | Sequence[Path] | None] | None = None,
        owner: str | None = None,
    ) -> OutputFolder:
        """Check every rule of the module docstring for ``names`` in ``path``; create it.

        Parameters
        ----------
        option : str
            The option as typed, for messages (``"--out"``).
        path : Path
            The output folder.
        names : iterable of str
            Every file the run will write, relative to ``path`` (``"c/ismc/Makefile"``).
        force : bool
            Replace files the manifest does not list or that changed since.
        inputs : mapping, optional
            Option as typed to the path or paths the command reads; none of
            them may be a file the run writes or removes, whatever ``force``.
        owner : str, optional
            The command writing (``"export"``); what the same owner wrote
            before and does not write now is removed at :meth:`commit`.

        Raises
        ------
        OutputPathError
            ``path`` is a file, cannot be created or is not writable; an input
            would be written or removed; a target is a link, a device or a folder.
        OutputConflictError
            A file to be written exists and is not the toolbox's unchanged output
            (unless ``force``); the message names it.
        """
        folder = cls(
            option=option,
            destination=Path(path),
            names=tuple(names),
            force=force,
            inputs=tuple(_flat_inputs(inputs)),
            owner=owner,
        )
        folder._check()
        folder._create(folder.destination)
        probe_folder(folder.option, folder.destination)
        return folder

    @classmethod
    def check(
        cls,
        option: str,
        path: Path,
        names: Iterable[str],
        *,
        force: bool = False,
        inputs: Mapping[str, Path | Sequence[Path] | None] | None = None,
    ) -> None:
        """The checks of :meth:`prepare`, creating nothing (for a caller that prepares later)."""
        cls(
            option=option,
            destination=Path(path),
            names=tuple(names),
            force=force,
            inputs=tuple(_flat_inputs(inputs)),
        )._check()

    # -- checks ----------------------------------------------------------------------------

    def _check(self) -> None:
        where = self.destination
        if where.exists() and not where.is_dir():
            raise OutputPathError(f"{self.option} {where}: is a file; expected a folder")
        if os.path.lexists(where) and not where.exists():
            raise OutputPathError(
                f"{self.option} {where}: is a symbolic link to nothing; expected a folder"
            )
        refuse_special(self.option, where / MANIFEST_NAME)
        manifest = _read_manifest(where) if where.is_dir() else _Manifest()
        if manifest is None:
            if not self.force:
                raise OutputConflictError(
                    f"{self.option} {where}: {MANIFEST_NAME} there was not written by "
                    "omni-toolbox; give --force to replace it, or choose another folder"
                )
            manifest = _Manifest()
        self._known = manifest
        self._refuse_inputs()
        foreign = []
        for name in self.names:
            target = where / name
            self._refuse_linked_folders(name)
            refuse_special(self.option, target)
            if not os.path.lexists(target):
                continue
            if not manifest.ours(name, _digest(target)):
                foreign.append(name)
        if foreign and not self.force:
            more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
            raise OutputConflictError(
                f"{self.option} {where}: would replace {where / foreign[0]}{more}, "
                "which omni-toolbox did not write there or which was changed since; "
                "give --force to replace, or choose another folder"
            )

    def _refuse_inputs(self) -> None:
        """No input may be a file this run writes or removes (``--force`` or not)."""
        touched = [*self.names, MANIFEST_NAME, *self._stale_names()]
        for source, read in self.inputs:
            for name in touched:
                target = self.destination / name
                if os.path.lexists(target) and _same_file(target, read):
                    raise OutputPathError(
                        f"{self.option} {self.destination}: the run would replace {target}, "
                        f"the input {source} {read}; choose another folder "
                        "(--force never replaces an input)"
                    )

    def _stale_names(self) -> list[str]:
        """What the same owner wrote before and this run does not write."""
        return [
            name
            for name in self._known.files
            if name not in self.names
            and name != MANIFEST_NAME
            and self._known.owners.get(name) == self.owner
        ]

    def _refuse_linked_folders(self, name: str) -> None:
        """No folder between :attr:`destination` and ``name`` may be a link or a file."""
        current = self.destination
        for part in PurePosixPath(name).parts[:-1]:
            current = current / part
            if current.is_symlink():
                raise OutputPathError(
                    f"{self.option} {current}: is a symbolic link; the toolbox writes only "
                    "into real folders"
                )
            if current.exists() and not current.is_dir():
                raise OutputPathError(
                    f"{self.option} {current}: is a file; the toolbox needs a folder there"
                )

    def _create(self, folder: Path) -> None:
        missing = []
        current = folder
        while not os.path.lexists(current):
            missing.append(current)
            current = current.parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise OutputPathError(
                f"{self.option} {folder}: cannot create ({_reason(error)})"
            ) from None
        self._created.extend(reversed(missing))

    # -- the run ----------------------------------------------------------------------------

    def _open(self) -> None:
        """Lock :attr:`destination`, check again under the lock, open the temporary folder."""
        try:
            self._take_lock()
            self._check()
            self._remove_leftovers()
            try:
                made = tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=self.destination)
                # Spelled as the destination is (relative or not), for _relocate.
                staging = self.destination / Path(made).name
            except OSError as error:
                raise OutputPathError(
                    f"{self.option} {self.destination}: cannot write there ({_reason(error)})"
                ) from None
            self._staging = self._staged = staging
            for name in self.names:
                (staging / name).parent.mkdir(parents=True, exist_ok=True)
        except BaseException:
            self._discard()
            raise

    def _take_lock(self) -> None:
        for _ in range(20):
            self._create(self.destination)
            flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0)
            try:
                handle = os.open(self.destination, flags)
            except FileNotFoundError:
                continue  # removed meanwhile: create it again
            except OSError as error:
                raise OutputPathError(
                    f"{self.option} {self.destination}: cannot open ({_reason(error)})"
                ) from None
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as error:
                if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    os.close(handle)
                    raise OutputConflictError(
                        f"{self.option} {self.destination}: another omni-toolbox run is "
                        "writing into this folder; wait for it to finish, or choose another "
                        "folder"
                    ) from None
                # A file system without locks: go on unlocked.
            try:
                here = os.stat(self.destination)
            except OSError:
                here = None
            mine = os.fstat(handle)
            if here is not None and (here.st_dev, here.st_ino) == (mine.st_dev, mine.st_ino):
                self._lock = handle
                return
            os.close(handle)  # the folder was replaced while we waited: lock the new one
        raise OutputPathError(f"{self.option} {self.destination}: keeps changing; try again")

    def _remove_leftovers(self) -> None:
        """Temporary folders of runs that were killed (under the lock, none is in use)."""
        if self._lock is None:
            return
        with contextlib.suppress(OSError), os.scandir(self.destination) as entries:
            for entry in entries:
                if entry.name.startswith(STAGING_PREFIX) and entry.is_dir(follow_symlinks=False):
                    shutil.rmtree(entry.path, ignore_errors=True)

    def _discard(self) -> None:
        """Remove the temporary folder, the folders :meth:`prepare` made if empty; unlock."""
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None
        self.abandon()
        self._unlock()

    def _unlock(self) -> None:
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    def _require_open(self) -> Path:
        if self._staging is None:
            raise OutputPathError(
                f"{self.option} {self.destination}: not open for writing "
                "(use the OutputFolder in a with block, before commit)"
            )
        return self._staging

    def moved(self, path: Path) -> Path:
        """Where ``path``, written under the temporary folder, is after :meth:`commit`.

        A path under the temporary folder becomes the same path under
        :attr:`destination`; any other path is returned as it is. For records
        made while the run wrote (a figure's path in a result), once committed.
        """
        path = Path(path)
        if self._staged is None or not self._committed:
            return path
        try:
            return self.destination / path.relative_to(self._staged)
        except ValueError:
            return path

    def target(self, name: str) -> Path:
        """Where ``name`` (one of :attr:`names`) is: under :attr:`path`."""
        if name not in self.names:
            raise OutputPathError(f"{self.option}: {name} is not among the planned outputs")
        return self.path / name

    def write(self, writers: Mapping[str, Callable[[Path], object]]) -> None:
        """Write the named files together (:func:`atomic_write_many`) into :attr:`path`.

        ``writers`` maps each name (of :attr:`names`) to ``writer(temporary_path)``.
        """
        self._require_open()
        paths = {self.target(name): writer for name, writer in writers.items()}
        atomic_write_many(paths, option=self.option)
        self.record(writers)

    def record(self, names: Iterable[str]) -> None:
        """Record files that other code wrote under :attr:`path`."""
        staging = self._require_open()
        for name in names:
            if name not in self.names:
                raise OutputPathError(f"{self.option}: {name} is not among the planned outputs")
            if _digest(staging / name) is None:
                raise OutputPathError(f"{self.option} {self.destination / name}: was not written")
            self._written[name] = ""

    def commit(self) -> None:
        """Move this run's files into place, remove the owner's stale ones, write the manifest.

        Raises
        ------
        OutputPathError
            If a file cannot be moved into place (the message names it).
        """
        staging = self._require_open()
        where = self.destination
        self._relocate(staging)
        written = {name: _digest(staging / name) or "" for name in self._written}
        old = self._known
        stale = {
            name: digest
            for name in self._stale_names()
            if name not in written
            and (digest := old.files[name]) == _digest(where / name)
            and not any(_same_file(where / name, read) for _, read in self.inputs)
        }
        kept = {
            name: digest
            for name, digest in old.files.items()
            if name not in written and name not in stale and _digest(where / name) == digest
        }
        owners = {name: old.owners[name] for name in kept if name in old.owners}
        if self.owner is not None:
            owners.update(dict.fromkeys(written, self.owner))
        # Until the renames end, both the old and the new files count as the toolbox's.
        replacing = {
            name: digest
            for name in written
            if (digest := _digest(where / name) or "") and old.ours(name, digest)
        }
        with deferred_signals():
            # A kill from here on leaves a manifest that knows both versions of every file.
            self._write_manifest({**kept, **stale, **written}, owners, previous=replacing)
            for name in sorted(written):
                destination = where / name
                try:
                    self._refuse_linked_folders(name)
                    destination.parent.mkdir(parents=True, exist_ok=True)
                    refuse_special(self.option, destination)
                    os.replace(staging / name, destination)
                except OSError as error:
                    raise OutputPathError(
                        f"{self.option} {destination}: cannot write ({_reason(error)})"
                    ) from None
            for name in stale:
                with contextlib.suppress(OSError):
                    (where / name).unlink()
                    self._remove_empty_parents(name)
            self._write_manifest({**kept, **written}, owners)
            self._committed = True
            shutil.rmtree(staging, ignore_errors=True)
            self._staging = None
            self._unlock()

    def _relocate(self, staging: Path) -> None:
        """In this run's text files, the temporary folder's name becomes the destination's.

        (A report naming ``out/.omni-toolbox-partial-x/c/ismc`` names ``out/c/ismc``.)
        """
        pairs = [(str(staging), str(self.destination))]
        with contextlib.suppress(OSError):
            pairs.append((str(staging.resolve()), str(self.destination.resolve())))
        for name in self._written:
            path = staging / name
            with contextlib.suppress(OSError):
                if path.stat().st_size > _RELOCATE_LIMIT:
                    continue
                data = path.read_bytes()
                if not any(old.encode() in data for old, _ in pairs):
                    continue
                try:
                    text = data.decode("utf-8")
                except UnicodeDecodeError:
                    continue
                for old, new in pairs:
                    text = text.replace(old, new)
                path.write_bytes(text.encode("utf-8"))

    def _remove_empty_parents(self, name: str) -> None:
        current = (self.destination / name).parent
        while current != self.destination and self.destination in current.parents:
            try:
                current.rmdir()
            except OSError:
                return
            current = current.parent

    def _write_manifest(
        self,
        files: Mapping[str, str],
        owners: Mapping[str, str],
        *,
        previous: Mapping[str, str] | None = None,
    ) -> None:
        data: dict[str, object] = {"generator": _GENERATOR, "files": dict(sorted(files.items()))}
        if owners:
            data["owners"] = dict(sorted(owners.items()))
        if previous:
            data["previous"] = dict(sorted(previous.items()))
        text = json.dumps(data, indent=2) + "\n"
        atomic_write(
            self.destination / MANIFEST_NAME,
            lambda temporary: temporary.write_text(text, encoding="utf-8"),
            option=self.option,
        )

    def abandon(self) -> None:
        """Remove the folders :meth:`prepare` created, deepest first, where still empty."""
        for folder in reversed(self._created):
            with contextlib.suppress(OSError):
                folder.rmdir()
        self._created.clear()

    def __enter__(self) -> OutputFolder:
        self._open()
        return self

    def __exit__(self, kind: object, error: object, trace: object) -> None:
        if not self._committed:
            self._discard()
        else:
            self._unlock()
