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

:func:`check_outputs` applies every rule for one command at once; a command
calls it before its work, and writes nothing when it raises.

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
import signal
import stat
import tempfile
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from omni_toolbox.exceptions import InputFileError, OutputConflictError, OutputPathError

__all__ = [
    "atomic_write",
    "atomic_write_many",
    "check_file_output",
    "check_outputs",
    "check_paths_distinct",
    "check_regular_input",
    "deferred_signals",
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
    except (OSError, ValueError):
        return None
    return info.st_dev, info.st_ino


def _resolved(path: Path) -> Path:
    try:
        return path.resolve()
    except (OSError, RuntimeError, ValueError):  # a loop of links, say
        return Path(os.path.abspath(path))


def _same_file(first: Path, second: Path) -> bool:
    """The same file: the same resolved path, or the same device and inode (a hard link)."""
    if _resolved(first) == _resolved(second):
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
    _check_distinct(
        [(option, path) for option, path in inputs.items() if path is not None],
        [(option, path) for option, path in outputs.items() if path is not None],
    )


def _check_distinct(
    inputs: Sequence[tuple[str, Path]], outputs: Sequence[tuple[str, Path]]
) -> None:
    for option, path in outputs:
        for source, read in inputs:
            if _same_file(path, read):
                raise OutputPathError(
                    f"{option} {path}: the same file as the input {source} {read}; "
                    "writing it would destroy the input, choose another output"
                )
    for index, (option, path) in enumerate(outputs):
        for other, second in outputs[index + 1 :]:
            if _same_file(path, second):
                raise OutputPathError(
                    f"{option} {path} and {other} {second} are the same file; "
                    "give each output its own name"
                )


def refuse_special(option: str, path: Path) -> None:
    """An existing output must be a regular file (not a link, device, FIFO or folder)."""
    try:
        info = path.lstat()
    except (FileNotFoundError, NotADirectoryError):
        return
    except OSError as error:
        reason = error.strerror or str(error)
        raise OutputPathError(f"{option} {path}: cannot be examined ({reason})") from None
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


def check_regular_input(option: str, path: Path | None) -> None:
    """An input file must be a regular file (a link to one is fine): no FIFO, device or folder.

    Reading a FIFO blocks until someone writes to it, and ``/dev/zero`` never
    ends; both are refused before anything is opened. A missing file is left to
    the reader, whose message says so.

    Raises
    ------
    InputFileError
        Naming ``option`` and ``path``.
    """
    if path is None:
        return
    try:
        info = path.stat()
    except (FileNotFoundError, NotADirectoryError):
        return
    except OSError as error:
        reason = error.strerror or str(error)
        raise InputFileError(f"{option} {path}: cannot be read ({reason})") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputFileError(f"{option} {path}: is a directory; expected a file")
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(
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


def _flat_inputs(
    inputs: Mapping[str, Path | Sequence[Path] | None] | None,
) -> list[tuple[str, Path]]:
    """(option, path) for every path given, options with several paths repeated."""
    read: list[tuple[str, Path]] = []
    for option, given in (inputs or {}).items():
        if given is None:
            continue
        if isinstance(given, str | os.PathLike):
            read.append((option, Path(given)))
        else:
            read.extend((option, Path(path)) for path in given)
    return read


def check_outputs(
    inputs: Mapping[str, Path | Sequence[Path] | None],
    outputs: Mapping[str, tuple[Path | None, Sequence[str], str]],
    *,
    force: bool = False,
) -> None:
    """Every rule of the module docstring for one command's single-file outputs, at once.

    Call it before the command's work: when it returns, every output may be
    written (with :func:`atomic_write` or :func:`atomic_write_many`); when it
    raises, nothing has been written. It checks, in this order:

    1. no output is an input (the same path, a symbolic link to it, or a hard
       link: resolved paths and ``st_dev``/``st_ino`` are compared), and no two
       outputs are the same file (:func:`check_paths_distinct`);
    2. each output, if it exists, is a regular file, not a symbolic link, a
       device (``/dev/null``), a FIFO, a socket or a directory;
    3. each output's folder exists and takes a new file;
    4. an existing output of another kind (its suffix is not among the
       output's ``suffixes``) is replaced only with ``force``.

    Parameters
    ----------
    inputs : mapping
        Option as the user typed it (``"--robot"``, or the argument's name
        ``"PROFILE"``) to the path it read, a sequence of paths (``identify
        LOG...``), or None when not given.
    outputs : mapping
        Option as typed (``"--out"``) to ``(path, suffixes, kind)``: the path
        (None when not given), the lower-case suffixes of the output's own
        kind (``(".csv",)``) and what it is, for messages (``"CSV file"``).
    force : bool
        Replace existing files of another kind (rule 4); rules 1-3 hold all the same.

    Raises
    ------
    OutputPathError
        Rules 1-3, naming the option and the path.
    OutputConflictError
        Rule 4, naming the option and the path.

    Examples
    --------
    >>> check_outputs(  # doctest: +SKIP
    ...     {"--robot": robot, "LOG": logs},
    ...     {"--out": (out, (".toml",), "TOML file"),
    ...      "--uncertainty-out": (box, (".toml",), "TOML file")},
    ...     force=force,
    ... )
    """
    read = _flat_inputs(inputs)
    written = [(option, Path(spec[0])) for option, spec in outputs.items() if spec[0] is not None]
    _check_distinct(read, written)
    for option, (path, suffixes, kind) in outputs.items():
        if path is not None:
            check_file_output(option, Path(path), suffixes=suffixes, kind=kind, force=force)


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


_DEFERRED = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold Ctrl-C, SIGTERM and SIGHUP while the block runs; deliver them after it.

    For the renames that put a command's outputs in place: they take
    milliseconds, and an interruption among them would leave some files new
    and others old. Outside the main thread (where Python cannot set handlers)
    it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    # A handler installed outside Python (getsignal gives None) is left as it is.
    previous = {
        number: handler for number in _DEFERRED if (handler := signal.getsignal(number)) is not None
    }

    def hold(number: int, frame: object) -> None:
        caught.append(number)

    try:
        for number in previous:
            signal.signal(number, hold)
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        for number in dict.fromkeys(caught):
            signal.raise_signal(number)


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
        with deferred_signals():
            for temporary, path in staged:
                try:
                    os.replace(temporary, path)
                except OSError as error:
                    reason = error.strerror or str(error)
                    raise OutputPathError(f"{option} {path}: cannot write ({reason})") from None
