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

The rules for single files are in :mod:`omni_toolbox.app.outputs`; the manifest file is
:mod:`omni_toolbox.app.manifest_file`, the lock and the temporary folder
:mod:`omni_toolbox.app.staging`.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from omni_toolbox.app.manifest_file import (
    MANIFEST_NAME,
    Manifest,
    file_digest,
    read_manifest,
    write_manifest,
)
from omni_toolbox.app.outputs import (
    _flat_inputs,
    _same_file,
    atomic_write_many,
    deferred_signals,
    probe_folder,
    refuse_special,
)
from omni_toolbox.app.staging import (
    STAGING_PREFIX,
    lock_folder,
    reason,
    relocate,
    remove_leftovers,
)
from omni_toolbox.exceptions import OutputConflictError, OutputPathError

__all__ = ["MANIFEST_NAME", "STAGING_PREFIX", "OutputFolder", "export_file_names"]


def export_file_names(prefix: str, kind: str) -> tuple[str, ...]:
    """The files :func:`omni_toolbox.codegen.export_controller` writes, relative to its folder.

    The export's documented layout (README, C API); ``tests`` check that it
    matches what an export writes.
    """
    api = f"{prefix}_{kind}"
    return (f"{api}.h", f"{api}.c", "Makefile", "CMakeLists.txt", "example/main.c")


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
    _known: Manifest = field(default_factory=Manifest)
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
        manifest = read_manifest(where) if where.is_dir() else Manifest()
        if manifest is None:
            if not self.force:
                raise OutputConflictError(
                    f"{self.option} {where}: {MANIFEST_NAME} there was not written by "
                    "omni-toolbox; give --force to replace it, or choose another folder"
                )
            manifest = Manifest()
        self._known = manifest
        self._refuse_inputs()
        foreign = []
        for name in self.names:
            target = where / name
            self._refuse_linked_folders(name)
            refuse_special(self.option, target)
            if not os.path.lexists(target):
                continue
            if not manifest.ours(name, file_digest(target)):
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
                f"{self.option} {folder}: cannot create ({reason(error)})"
            ) from None
        self._created.extend(reversed(missing))

    # -- the run ----------------------------------------------------------------------------

    def _open(self) -> None:
        """Lock :attr:`destination`, check again under the lock, open the temporary folder."""
        try:
            self._lock = lock_folder(self.option, self.destination, self._create)
            self._check()
            remove_leftovers(self.destination)  # under the lock, none is in use
            try:
                made = tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=self.destination)
                # Spelled as the destination is (relative or not), for staging.relocate.
                staging = self.destination / Path(made).name
            except OSError as error:
                raise OutputPathError(
                    f"{self.option} {self.destination}: cannot write there ({reason(error)})"
                ) from None
            self._staging = self._staged = staging
            for name in self.names:
                (staging / name).parent.mkdir(parents=True, exist_ok=True)
        except BaseException:
            self._discard()
            raise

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
            if file_digest(staging / name) is None:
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
        relocate(staging, self.destination, self._written)
        written = {name: file_digest(staging / name) or "" for name in self._written}
        old = self._known
        stale = {
            name: digest
            for name in self._stale_names()
            if name not in written
            and (digest := old.files[name]) == file_digest(where / name)
            and not any(_same_file(where / name, read) for _, read in self.inputs)
        }
        kept = {
            name: digest
            for name, digest in old.files.items()
            if name not in written and name not in stale and file_digest(where / name) == digest
        }
        owners = {name: old.owners[name] for name in kept if name in old.owners}
        if self.owner is not None:
            owners.update(dict.fromkeys(written, self.owner))
        # Until the renames end, both the old and the new files count as the toolbox's.
        replacing = {
            name: digest
            for name in written
            if (digest := file_digest(where / name) or "") and old.ours(name, digest)
        }
        with deferred_signals():
            # A kill from here on leaves a manifest that knows both versions of every file.
            write_manifest(
                where, {**kept, **stale, **written}, owners, option=self.option, previous=replacing
            )
            for name in sorted(written):
                destination = where / name
                try:
                    self._refuse_linked_folders(name)
                    destination.parent.mkdir(parents=True, exist_ok=True)
                    refuse_special(self.option, destination)
                    os.replace(staging / name, destination)
                except OSError as error:
                    raise OutputPathError(
                        f"{self.option} {destination}: cannot write ({reason(error)})"
                    ) from None
            for name in stale:
                with contextlib.suppress(OSError):
                    (where / name).unlink()
                    self._remove_empty_parents(name)
            write_manifest(where, {**kept, **written}, owners, option=self.option)
            self._committed = True
            shutil.rmtree(staging, ignore_errors=True)
            self._staging = None
            self._unlock()

    def _remove_empty_parents(self, name: str) -> None:
        current = (self.destination / name).parent
        while current != self.destination and self.destination in current.parents:
            try:
                current.rmdir()
            except OSError:
                return
            current = current.parent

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
