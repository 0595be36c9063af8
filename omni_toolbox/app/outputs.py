"""Where commands write: no file of the user's is replaced without consent.

Rules, checked before any long work starts:

* **No output is an input.** An output path may not be the same file as an
  input of the same command (``tune --robot r.toml --out r.toml``), and no
  two outputs of one command may be the same file (``simulate --csv x.png
  --plot x.png``). Paths are compared resolved, and by device and inode
  where both exist (a hard link or a second spelling is the same file).
* **Regular files only.** An output that exists must be a regular file: a
  device (``/dev/full``), a FIFO, a directory or a symbolic link is refused.
* **Single-file outputs** (``tune --out``, ``simulate --csv``/``--plot``,
  ``derive --latex``/``--markdown``) may replace an existing file of their own
  kind (its suffix, e.g. ``.toml`` for gains); an existing file of another kind
  (``derive --markdown r.toml``) is replaced only with ``--force``.
* **Folders** (``export``, ``design``, ``robustness``) keep a manifest of the
  files the toolbox wrote there (:mod:`omni_toolbox.app.manifest`).

Files are written to a temporary name beside their destination and renamed
into place, so an interrupted command leaves either the old file or the new
one, never a half-written file under the final name.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import secrets
import stat
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from omni_toolbox.exceptions import OutputConflictError, OutputPathError

__all__ = [
    "atomic_write",
    "atomic_write_many",
    "check_file_output",
    "check_paths_distinct",
    "probe_folder",
    "refuse_special",
    "sha256_of",
    "to_json",
]


def _finite_or_null(value: Any) -> Any:
    if isinstance(value, dict):
        return {key: _finite_or_null(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_or_null(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def to_json(value: Any, *, indent: int | None = None) -> str:
    """Standard JSON of ``value``: NaN and infinities as null, which strict parsers accept.

    (``json.dumps`` writes ``NaN`` and ``Infinity`` by default, which are not JSON.)
    """
    return json.dumps(_finite_or_null(value), indent=indent, allow_nan=False)


def sha256_of(path: Path) -> str:
    """The SHA-256 of the file at ``path``, hex."""
    digest = hashlib.sha256()
    with path.open("rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _identity(path: Path) -> tuple[int, int] | None:
    try:
        info = path.stat()
    except OSError:
        return None
    return info.st_dev, info.st_ino


def _same_file(first: Path, second: Path) -> bool:
    if first.resolve() == second.resolve():
        return True
    one, other = _identity(first), _identity(second)
    return one is not None and one == other


def check_paths_distinct(
    inputs: Mapping[str, Path | None], outputs: Mapping[str, Path | None]
) -> None:
    """No output may be an input, and no two outputs the same file (module docstring).

    Parameters
    ----------
    inputs, outputs : mapping
        Option as the user typed it (``"--robot"``) to its path, or None if not given.

    Raises
    ------
    OutputPathError
        Naming both options and the path.
    """
    given_outputs = [(option, path) for option, path in outputs.items() if path is not None]
    for option, path in given_outputs:
        for source, read in inputs.items():
            if read is not None and _same_file(path, read):
                raise OutputPathError(
                    f"{option} {path}: the same file as the input {source} {read}; "
                    "writing it would destroy the input, choose another output"
                )
    for index, (option, path) in enumerate(given_outputs):
        for other, second in given_outputs[index + 1 :]:
            if _same_file(path, second):
                raise OutputPathError(
                    f"{option} {path} and {other} {second} are the same file; "
                    "give each output its own name"
                )


def refuse_special(option: str, path: Path) -> None:
    """An existing output must be a regular file (not a link, device, FIFO or folder)."""
    try:
        info = path.lstat()
    except FileNotFoundError:
        return
    if stat.S_ISLNK(info.st_mode):
        raise OutputPathError(
            f"{option} {path}: is a symbolic link; give the path of a regular file"
        )
    if stat.S_ISDIR(info.st_mode):
        raise OutputPathError(f"{option} {path}: is a directory; expected a file name")
    if not stat.S_ISREG(info.st_mode):
        raise OutputPathError(
            f"{option} {path}: not a regular file (a device, FIFO or socket); "
            "give the path of a regular file"
        )


def probe_folder(option: str, folder: Path) -> None:
    """Fail now, not after the work, if ``folder`` cannot take a new file."""
    try:
        handle, name = tempfile.mkstemp(prefix=".omni-toolbox-probe-", dir=folder)
    except OSError as error:
        reason = error.strerror or str(error)
        raise OutputPathError(f"{option} {folder}: cannot write there ({reason})") from None
    os.close(handle)
    os.unlink(name)


def check_file_output(
    option: str, path: Path | None, *, suffixes: Sequence[str], kind: str, force: bool = False
) -> None:
    """A single-file output: writable, a regular file, and not another kind of file.

    Parameters
    ----------
    option : str
        The option as typed, for the message (``"--csv"``).
    path : Path or None
        Nothing is checked when None.
    suffixes : sequence of str
        The suffixes of the output's own kind (``(".csv",)``), lower case.
    kind : str
        What the output is, for the message (``"CSV file"``).
    force : bool
        Replace an existing file of another kind all the same.

    Raises
    ------
    OutputPathError
        The folder is missing or not writable, or the path is not a regular file.
    OutputConflictError
        The file exists, is of another kind, and ``force`` is False.
    """
    if path is None:
        return
    refuse_special(option, path)
    folder = path.parent
    if not folder.is_dir():
        raise OutputPathError(f"{option} {path}: cannot write: directory {folder} not found")
    if path.exists() and path.suffix.lower() not in suffixes and not force:
        raise OutputConflictError(
            f"{option} {path}: exists and is not a {kind} ({', '.join(suffixes)}); "
            "give --force to replace it, or choose another name"
        )
    probe_folder(option, folder)


@contextlib.contextmanager
def _temporary_beside(path: Path) -> Iterator[Path]:
    """A fresh temporary path in ``path``'s folder with ``path``'s suffix; removed unless used.

    Created with mode 0666 less the umask, as the file itself would be.
    """
    for _ in range(100):
        temporary = path.with_name(f".{path.stem}.partial-{secrets.token_hex(4)}{path.suffix}")
        try:
            os.close(os.open(temporary, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
            break
        except FileExistsError:
            continue
    else:  # pragma: no cover - 100 collisions of 32 random bits
        raise OutputPathError(f"{path}: no free temporary name beside it")
    try:
        yield temporary
    finally:
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()


def atomic_write(path: Path, writer: Callable[[Path], object], *, option: str) -> None:
    """Write ``path`` by ``writer(temporary)`` beside it, then rename it into place.

    Raises
    ------
    OutputPathError
        If writing fails (disk full, permission), naming ``option`` and ``path``.
    """
    atomic_write_many({path: writer}, option=option)


def atomic_write_many(writers: Mapping[Path, Callable[[Path], object]], *, option: str) -> None:
    """Write every file to a temporary name first, then rename them all into place.

    An interruption before the renames leaves none of the new files; the
    renames themselves take microseconds.

    Raises
    ------
    OutputPathError
        If writing fails (disk full, permission), naming ``option`` and the file.
    """
    for path in writers:
        refuse_special(option, path)
    with contextlib.ExitStack() as stack:
        staged = []
        for path, writer in writers.items():
            try:
                temporary = stack.enter_context(_temporary_beside(path))
                writer(temporary)
            except OSError as error:
                reason = error.strerror or str(error)
                raise OutputPathError(f"{option} {path}: cannot write ({reason})") from None
            staged.append((temporary, path))
        for temporary, path in staged:
            try:
                os.replace(temporary, path)
            except OSError as error:
                reason = error.strerror or str(error)
                raise OutputPathError(f"{option} {path}: cannot write ({reason})") from None
