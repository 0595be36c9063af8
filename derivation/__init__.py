"""Symbolic derivation (SymPy) of eqs. (1)-(9) and of the integral sliding mode law.

Kao, Chiou and Ho, "Integral Sliding Mode Control for Trajectory Tracking
Control of an Omnidirectional Mobile Robot" (ASCC 2011).

* :func:`derive` follows the paper's route to eq. (9) for any wheel layout and
  returns a frozen :class:`SymbolicModel`;
* :func:`derive_kane` is the independent route by Kane's method;
* :mod:`derivation.proofs` and :mod:`derivation.ismc` hold the symbolic proofs
  (each returns ``None`` or raises :class:`ProofError`);
* :mod:`derivation.consistency` compares the model with :mod:`omni_toolbox.model`;
* :func:`run_checks` runs all of it, as ``omni-toolbox derive --check`` does.

This package imports SymPy; :mod:`omni_toolbox` never imports it.
"""

from __future__ import annotations

from derivation.checks import CheckReport, CheckResult, run_checks
from derivation.consistency import LambdifiedModel, lambdify_model
from derivation.ismc import IsmcDerivation, derive_ismc, prove_ismc
from derivation.kane import KaneModel, derive_kane
from derivation.model import (
    PAPER_WHEEL_ANGLES,
    ClosedForms,
    Equation,
    SymbolicModel,
    angles_from_degrees,
    derive,
)
from derivation.proofs import PROOFS, Proof, ProofError, applicable_proofs
from derivation.render import latex_document, markdown_document, text
from derivation.symbols import PARAMETER_FIELDS, RobotSymbols, robot_symbols

__all__ = [
    "PAPER_WHEEL_ANGLES",
    "PARAMETER_FIELDS",
    "PROOFS",
    "CheckReport",
    "CheckResult",
    "ClosedForms",
    "Equation",
    "IsmcDerivation",
    "KaneModel",
    "LambdifiedModel",
    "Proof",
    "ProofError",
    "RobotSymbols",
    "SymbolicModel",
    "angles_from_degrees",
    "applicable_proofs",
    "derive",
    "derive_ismc",
    "derive_kane",
    "lambdify_model",
    "latex_document",
    "markdown_document",
    "prove_ismc",
    "robot_symbols",
    "run_checks",
    "text",
]
