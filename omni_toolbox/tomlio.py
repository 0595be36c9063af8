"""Reading the user's TOML files (robot, gains, uncertainty) with one-line errors.

Every failure to read is an :class:`~omni_toolbox.exceptions.InputFileError`
naming the file and what is wrong with it, so the command line can print one
line and exit with status 2.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from omni_toolbox.exceptions import InputFileError

__all__ = ["read_toml"]


def read_toml(path: str | Path, *, what: str) -> dict[str, Any]:
    """The TOML document at ``path``; ``what`` names the file's role ("robot file").

    Raises
    ------
    InputFileError
        If the file is missing, a directory, unreadable or not valid TOML.
    """
    path = Path(path)
    try:
        with path.open("rb") as stream:
            return tomllib.load(stream)
    except FileNotFoundError:
        raise InputFileError(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise InputFileError(f"{path}: {what} is a directory, expected a TOML file") from None
    except PermissionError:
        raise InputFileError(f"{path}: {what} cannot be read (permission denied)") from None
    except tomllib.TOMLDecodeError as error:
        raise InputFileError(f"{path}: not valid TOML ({error})") from None
    except UnicodeDecodeError:
        raise InputFileError(f"{path}: not valid TOML (not UTF-8 text)") from None
