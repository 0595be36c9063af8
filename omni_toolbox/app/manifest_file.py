"""The manifest of an output folder: what the toolbox wrote there, read and written safely.

:data:`MANIFEST_NAME` holds the relative names and SHA-256 of the files the toolbox
wrote into a folder, and which command wrote each (:class:`Manifest`). It is read
without ever opening anything but a regular file or blocking (a FIFO of that name),
and a manifest the toolbox did not write (too large, not JSON, another generator,
names outside the folder) is not one (:func:`read_manifest` returns None).
:class:`omni_toolbox.app.manifest.OutputFolder` applies the rules on top.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from omni_toolbox.app.outputs import atomic_write

__all__ = ["MANIFEST_NAME", "Manifest", "file_digest", "inside", "read_manifest", "write_manifest"]

MANIFEST_NAME = "omni-toolbox-manifest.json"
"""The manifest of a folder the toolbox writes into: relative names and SHA-256."""

_GENERATOR = "omni-toolbox"
_MANIFEST_LIMIT = 16 << 20
"""A manifest larger than this (bytes) is not one the toolbox wrote."""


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


def file_digest(path: Path) -> str | None:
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
class Manifest:
    """What the manifest records (module docstring)."""

    files: dict[str, str] = field(default_factory=dict)
    """Name -> SHA-256 of what the toolbox wrote."""
    previous: dict[str, str] = field(default_factory=dict)
    """Name -> SHA-256 of what a run was replacing when it stopped during its renames."""
    owners: dict[str, str] = field(default_factory=dict)
    """Name -> the command that wrote it (absent for manifests of earlier versions)."""

    def ours(self, name: str, digest: str | None) -> bool:
        """Whether ``digest`` is what the toolbox wrote as ``name`` (or was replacing)."""
        return digest is not None and digest in (self.files.get(name), self.previous.get(name))


def _strings(value: object) -> dict[str, str] | None:
    if not isinstance(value, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in value.items()
    ):
        return None
    # Only plain relative names inside the folder count (a manifest is a file anyone can edit).
    return {name: text for name, text in value.items() if inside(name)}


def read_manifest(folder: Path) -> Manifest | None:
    """The folder's manifest; empty if there is none, None if it is not the toolbox's.

    Never opens anything but a regular file, and never blocks (a FIFO of that name).
    """
    path = folder / MANIFEST_NAME
    handle = _open_regular(path)
    if handle is None:
        return Manifest() if not os.path.lexists(path) else None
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
    return Manifest(files, previous, owners)


def inside(name: str) -> bool:
    path = PurePosixPath(name)
    return bool(name) and not path.is_absolute() and ".." not in path.parts and name != "."


def write_manifest(
    folder: Path,
    files: Mapping[str, str],
    owners: Mapping[str, str],
    *,
    option: str,
    previous: Mapping[str, str] | None = None,
) -> None:
    """Write ``folder``'s manifest atomically: names to SHA-256, their owners, and ``previous``.

    ``previous`` lists what a run is replacing while its renames go on, so that an
    interrupted run leaves a manifest that knows both versions of every file.
    """
    data: dict[str, object] = {"generator": _GENERATOR, "files": dict(sorted(files.items()))}
    if owners:
        data["owners"] = dict(sorted(owners.items()))
    if previous:
        data["previous"] = dict(sorted(previous.items()))
    text = json.dumps(data, indent=2) + "\n"
    atomic_write(
        folder / MANIFEST_NAME,
        lambda temporary: temporary.write_text(text, encoding="utf-8"),
        option=option,
    )
