"""The seal that ties a gains file's certificate to what it certifies.

A gains file (:class:`omni_toolbox.gains.Gains`) says whether its design is
certified (``certified``, ``certificate``). That claim holds only for the very
gains, robot, uncertainty box (with its loads), design scenarios (recorded in
``[spec]``) and sample time it was computed for, and only as this version of the
tool computes it. The seal is the digest of all of them::

    seal = "omni-toolbox <version> sha256:<64 hex digits>"

the SHA-256 of the canonical JSON (:func:`canonical`) of the gains record
without its ``seal`` key, preceded by the tool's name and version. Every gains
file the tool writes carries one (:meth:`Gains.to_dict`). On reading,
:func:`check_seal` recomputes it: a file whose seal is missing, was issued by
another version, or does not match its own content is read as **not certified**
(:data:`MISMATCH`), whatever its ``certified`` line says. So editing
``certified = false`` to ``true``, a gain, or a robot parameter, or deleting the
certificate lines, does not make a claim the tool did not make.

The seal is a digest, not a signature: anyone can recompute it, so it guards
against edits and stale files, not against a user who forges one on purpose.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any

__all__ = ["MISMATCH", "SEAL_KEY", "UNSEALED", "check_seal", "digest", "seal"]

SEAL_KEY = "seal"
"""The key of the seal in a gains file, next to ``certified`` and ``certificate``."""

MISMATCH = "the certificate does not match the gains/robot it was issued for"
"""The start of the reason given for a seal that does not match its file."""

UNSEALED = "the file carries no sealed certificate (tune and design write one)"
"""The reason given for a file with neither a seal nor a claim (written by hand)."""

_TOOL = "omni-toolbox"


def _version() -> str:
    from omni_toolbox import __version__

    return __version__


def canonical(record: Mapping[str, Any]) -> bytes:
    """``record`` without its seal as canonical JSON: sorted keys, no spaces, UTF-8.

    Floats are written as Python's shortest round-trip form, which TOML keeps
    exactly, so a file read back gives the same bytes as the record it was
    written from.
    """
    body = {key: value for key, value in record.items() if key != SEAL_KEY}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return text.encode("utf-8")


def digest(record: Mapping[str, Any], version: str | None = None) -> str:
    """SHA-256 hex digest of ``record`` (:func:`canonical`) for tool ``version``."""
    version = _version() if version is None else version
    payload = f"{_TOOL} {version}\n".encode() + canonical(record)
    return hashlib.sha256(payload).hexdigest()


def seal(record: Mapping[str, Any]) -> str:
    """The seal of ``record`` for this version of the tool (module docstring)."""
    return f"{_TOOL} {_version()} sha256:{digest(record)}"


def check_seal(record: Mapping[str, Any], found: object) -> str | None:
    """Why ``found``, the seal read with ``record``, does not tie it; None when it does.

    Parameters
    ----------
    record : mapping
        The gains record as the tool writes it (:meth:`Gains.to_dict`), seal aside.
    found : object
        The file's ``seal`` value, or None when the file has none.

    Returns
    -------
    str or None
        One line: :data:`UNSEALED` for a file with neither seal nor claim, else a
        reason starting with :data:`MISMATCH`; None when the seal ties the record.
    """
    if found is None:
        if "certified" not in record and "certificate" not in record:
            return UNSEALED
        return f"{MISMATCH} (the file carries no seal; tune and design write one)"
    parts = found.split(" ") if isinstance(found, str) else []
    if len(parts) != 3 or parts[0] != _TOOL or not parts[2].startswith("sha256:"):
        shown = repr(found) if len(repr(found)) <= 60 else repr(found)[:57] + "..."
        return f"{MISMATCH} (its seal {shown} is not '{_TOOL} <version> sha256:<digest>')"
    version = parts[1]
    if version != _version():
        return (
            f"{MISMATCH} (issued by {_TOOL} {version}, this is {_version()}; "
            "run tune again to certify with this version)"
        )
    if parts[2].removeprefix("sha256:") != digest(record):
        return (
            f"{MISMATCH} (its claim, gains, robot, box, loads, scenarios or sample time were "
            "changed after it was sealed)"
        )
    return None
