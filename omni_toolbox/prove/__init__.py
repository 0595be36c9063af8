"""Exported C proven free of run-time errors: Frama-C Eva on the header's contract.

:func:`prove_export` writes a Frama-C driver for an exported folder (every input any
value of its C type, NaN and infinities included; any sequence of ``reset``, ``step``
and ``set_parameters`` calls, :mod:`omni_toolbox.prove.driver`), runs ``frama-c -eva``
with the settings :data:`EVA_SETTINGS` and returns a :class:`ProofResult`: per function
the alarms by kind and the properties proven, and one verdict. Frama-C is Debian's
``frama-c-base`` (:data:`DEBIAN_PACKAGE`); without it :func:`require_frama_c` raises
:class:`~omni_toolbox.exceptions.ToolchainError` naming the package.

The float and double exports declare ACSL contracts for CasADi's clips
(``casadi_fmax``/``casadi_fmin``, :func:`omni_toolbox.codegen.wrapper.clip_contracts`):
Eva uses them instead of the bodies (its float comparisons never remove NaN, so from a
body it would find a clipped voltage possibly NaN), and the same run has WP prove them
on the bodies with Z3 (:data:`WP_SETTINGS`; Debian packages :data:`WP_PACKAGES`, checked
by :func:`require_wp`).

On a refused call the state is unchanged: two more Eva runs
(:mod:`omni_toolbox.prove.unchanged`) prove per exported function that a nonzero status
writes no element of the state (``reset`` of a ``--parameters vector`` export: only
``ready``, to 0, on ``ERR_PARAMETER``; on ``ERR_INPUT``/``ERR_NUMERIC`` not the
controller's own state, while ``p``, ``q`` and ``ready`` are rewritten by its
``set_parameters(st, st->p)``), under the absence of run-time errors the first run
establishes (:attr:`ProofResult.state_claims`).
"""

from __future__ import annotations

from omni_toolbox.prove.driver import ExportInfo, describe, driver_text
from omni_toolbox.prove.result import Alarm, FunctionProof, ProofResult, StateClaim
from omni_toolbox.prove.run import (
    DEBIAN_PACKAGE,
    EVA_SETTINGS,
    STATE_SETTINGS,
    WP_PACKAGES,
    WP_SETTINGS,
    prove_export,
    require_frama_c,
    require_wp,
)

__all__ = [
    "DEBIAN_PACKAGE",
    "EVA_SETTINGS",
    "STATE_SETTINGS",
    "WP_PACKAGES",
    "WP_SETTINGS",
    "Alarm",
    "ExportInfo",
    "FunctionProof",
    "ProofResult",
    "StateClaim",
    "describe",
    "driver_text",
    "prove_export",
    "require_frama_c",
    "require_wp",
]
