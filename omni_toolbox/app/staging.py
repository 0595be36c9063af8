"""The run's side of an output folder: its lock, its temporary folder, the leftovers of killed runs.

:class:`omni_toolbox.app.manifest.OutputFolder` writes every file into a temporary
folder ``.omni-toolbox-partial-*`` (:data:`STAGING_PREFIX`) inside the destination,
holding an exclusive ``fcntl.flock`` on the destination itself (:func:`lock_folder`);
under the lock, temporary folders of killed runs are removed
(:func:`remove_leftovers`), and before the renames the temporary folder's name in
the run's text files becomes the destination's (:func:`relocate`).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
from collections.abc import Callable, Iterable
from pathlib import Path

from omni_toolbox.exceptions import OutputConflictError, OutputPathError

__all__ = ["STAGING_PREFIX", "lock_folder", "reason", "relocate", "remove_leftovers"]

STAGING_PREFIX = ".omni-toolbox-partial-"
"""Name prefix of the temporary folder a run writes into before its files move into place."""

_RELOCATE_LIMIT = 64 << 20
"""Text outputs up to this size (bytes) are searched for the temporary folder's name."""

_ATTEMPTS = 20
"""How often a folder replaced while its lock was awaited is locked again."""


def reason(error: OSError) -> str:
    """The system's words for ``error``."""
    return error.strerror or str(error)


def lock_folder(option: str, destination: Path, create: Callable[[Path], None]) -> int:
    """An open descriptor of ``destination`` holding its exclusive lock.

    ``create(destination)`` makes it if it is missing (it may be removed meanwhile).
    On a file system without locks the descriptor is returned unlocked.

    Raises
    ------
    OutputConflictError
        Another run holds the lock.
    OutputPathError
        The folder cannot be opened, or keeps being replaced.
    """
    for _ in range(_ATTEMPTS):
        create(destination)
        flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0)
        try:
            handle = os.open(destination, flags)
        except FileNotFoundError:
            continue  # removed meanwhile: create it again
        except OSError as error:
            raise OutputPathError(
                f"{option} {destination}: cannot open ({reason(error)})"
            ) from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                os.close(handle)
                raise OutputConflictError(
                    f"{option} {destination}: another omni-toolbox run is writing into this "
                    "folder; wait for it to finish, or choose another folder"
                ) from None
            # A file system without locks: go on unlocked.
        try:
            here = os.stat(destination)
        except OSError:
            here = None
        mine = os.fstat(handle)
        if here is not None and (here.st_dev, here.st_ino) == (mine.st_dev, mine.st_ino):
            return handle
        os.close(handle)  # the folder was replaced while we waited: lock the new one
    raise OutputPathError(f"{option} {destination}: keeps changing; try again")


def remove_leftovers(destination: Path) -> None:
    """Remove the temporary folders of runs that were killed (call it under the lock)."""
    with contextlib.suppress(OSError), os.scandir(destination) as entries:
        for entry in entries:
            if entry.name.startswith(STAGING_PREFIX) and entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path, ignore_errors=True)


def relocate(staging: Path, destination: Path, names: Iterable[str]) -> None:
    """In the text files ``names`` under ``staging``, its name becomes ``destination``'s.

    (A report naming ``out/.omni-toolbox-partial-x/c/ismc`` names ``out/c/ismc``.)
    """
    pairs = [(str(staging), str(destination))]
    with contextlib.suppress(OSError):
        pairs.append((str(staging.resolve()), str(destination.resolve())))
    for name in names:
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
