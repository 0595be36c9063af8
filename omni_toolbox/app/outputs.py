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
* **Folders** (``export``, ``design``, ``robustness``) keep a manifest,
  :data:`MANIFEST_NAME`, of the files the toolbox wrote there with their
  SHA-256. Into a new or empty folder, or over their own earlier output that is
  unchanged since, they write freely; a file the manifest does not list, or one
  whose content changed since, is never overwritten: the command stops with
  exit status 2 naming it, unless ``--force``. Files of the folder that the
  command does not write are left alone.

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
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omni_toolbox.exceptions import OutputConflictError, OutputPathError

__all__ = [
    "MANIFEST_NAME",
    "OutputFolder",
    "atomic_write",
    "atomic_write_many",
    "check_file_output",
    "check_paths_distinct",
    "export_file_names",
    "sha256_of",
    "to_json",
]

MANIFEST_NAME = "omni-toolbox-manifest.json"
"""The manifest of a folder the toolbox writes into: relative names and SHA-256."""

_GENERATOR = "omni-toolbox"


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


def _refuse_special(option: str, path: Path) -> None:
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


def _probe_folder(option: str, folder: Path) -> None:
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
    _refuse_special(option, path)
    folder = path.parent
    if not folder.is_dir():
        raise OutputPathError(f"{option} {path}: cannot write: directory {folder} not found")
    if path.exists() and path.suffix.lower() not in suffixes and not force:
        raise OutputConflictError(
            f"{option} {path}: exists and is not a {kind} ({', '.join(suffixes)}); "
            "give --force to replace it, or choose another name"
        )
    _probe_folder(option, folder)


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
        _refuse_special(option, path)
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
    return dict(files)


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
            _refuse_special(self.option, target)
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
        _probe_folder(self.option, self.path)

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
