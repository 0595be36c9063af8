"""Reading the user's TOML files (robot, gains, uncertainty) with one-line errors.

Every failure to read is an :class:`~omni_toolbox.exceptions.InputFileError`
naming the file and what is wrong with it, so the command line can print one
line and exit with status 2. Only regular files up to :data:`MAX_TOML_BYTES`
are read: a FIFO would block and ``/dev/zero`` would never end. A UTF-8 byte
order mark (which some editors write) is accepted.
"""

from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path
from typing import Any

from omni_toolbox.exceptions import InputFileError

__all__ = ["MAX_TOML_BYTES", "read_toml"]

MAX_TOML_BYTES = 1 << 20
"""Largest TOML file read, bytes (1 MiB; a robot or gains file is well under 2 KiB)."""


def read_toml(path: str | Path, *, what: str) -> dict[str, Any]:
    """The TOML document at ``path``; ``what`` names the file's role ("robot file").

    Raises
    ------
    InputFileError
        If the file is missing, not a regular file, larger than
        :data:`MAX_TOML_BYTES`, unreadable or not valid TOML.
    """
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise InputFileError(f"{path}: {what} not found") from None
    except PermissionError:
        raise InputFileError(f"{path}: {what} cannot be read (permission denied)") from None
    except OSError as error:
        raise InputFileError(f"{path}: {what} cannot be read ({error.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputFileError(f"{path}: {what} is a directory, expected a TOML file")
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(
            f"{path}: {what} is not a regular file (a device, FIFO or socket), expected a TOML file"
        )
    if info.st_size > MAX_TOML_BYTES:
        raise InputFileError(
            f"{path}: {what} is {info.st_size} bytes, more than the {MAX_TOML_BYTES} a TOML "
            "file may have"
        )
    try:
        # O_NONBLOCK: should the path have become a FIFO since the check, opening it must not hang.
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(descriptor, "rb") as stream:
            data = stream.read(MAX_TOML_BYTES + 1)
    except PermissionError:
        raise InputFileError(f"{path}: {what} cannot be read (permission denied)") from None
    except OSError as error:
        raise InputFileError(f"{path}: {what} cannot be read ({error.strerror})") from None
    if len(data) > MAX_TOML_BYTES:
        raise InputFileError(f"{path}: {what} is larger than {MAX_TOML_BYTES} bytes")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputFileError(f"{path}: not valid TOML (not UTF-8 text)") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputFileError(f"{path}: not valid TOML ({error})") from None
    except RecursionError:
        raise InputFileError(f"{path}: not valid TOML (nested too deeply)") from None
