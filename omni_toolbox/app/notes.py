"""The one line every command prints for gains whose certificate does not hold.

``tune --allow-saturation`` (and ``design``, which never stops for it) write
gains marked ``certified = false`` with the reason (``Gains.certificate``).
``simulate``, ``robustness``, ``export`` and ``design`` say so on stderr with
:func:`certificate_note`; ``report.md`` opens with it.
"""

from __future__ import annotations

from omni_toolbox.gains import Gains

__all__ = ["certificate_note", "certificate_reason"]


def certificate_reason(gains: Gains) -> str:
    """Why ``gains`` are not certified, without the leading "not certified: "."""
    reason = gains.certificate.removeprefix("not certified: ").strip()
    return reason or "no reason recorded"


def certificate_note(gains: Gains) -> str | None:
    """``"note: ... NOT CERTIFIED ..."`` for gains marked not certified, else None.

    Gains whose certification is unknown (``certified is None``: the documented
    defaults built in code) get no note: nothing was claimed for them either way. A
    file without a matching seal reads as not certified (:mod:`omni_toolbox.certificate_seal`)
    and gets the note.
    """
    if gains.certified is not False:
        return None
    return (
        "note: these gains are NOT CERTIFIED, so |s| <= Phi and the error bound are not "
        f"guaranteed, because {certificate_reason(gains)}"
    )
