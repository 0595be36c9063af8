"""C code generation of the control laws with CasADi, and its verification.

The law is the CasADi SX definition of :mod:`omni_toolbox.laws`, the same the
Python controllers and the compiled simulator evaluate. The public API:

* :func:`export_controller` ``(robot, gains, out_dir, *, kind, prefix, real,
  parametric) -> ExportResult``: writes ``<prefix>_<kind>.h/.c``, a
  ``Makefile``, a ``CMakeLists.txt`` and ``example/main.c``
  (:mod:`omni_toolbox.codegen.export`);
* :func:`verify_export` ``(result, ...) -> VerificationReport``: strict
  compilation, back-to-back against :mod:`omni_toolbox.control`, software in
  the loop on the paper's scenarios against the compiled simulator, ``make check``
  (:mod:`omni_toolbox.codegen.verify`);
* :func:`count_operations`: the floating-point operation count of the law;
* :func:`export_fixed` and :func:`verify_fixed`: the integer-only export
  (``--real fixed``) and its verification (:mod:`omni_toolbox.codegen.fixed`).

Modules, in the order the data flows: ``generate`` (the CasADi functions and
their C) with ``rewrite`` (SX rewrites: reciprocals, parameter divisions moved
into a setup function, the shared ``trig`` input, the fail-safe's check sum)
and ``postprocess`` (text transforms of CasADi's C); ``spec`` (what one export
is, status codes, parameter ranges), ``header``, ``wrapper`` (the fail-safe C
API) with ``trig`` (cos/sin with one argument reduction), ``buildfiles``,
``plant`` and ``example`` (the files written), ``export`` (writes them); then
``build`` (the compiler), ``harness`` (the C loaded with ctypes), ``checks``,
``backtoback``, ``failsafe``, ``sil`` and ``verify`` (the verification).

Importing this package does not import CasADi; the functions do.
"""

from __future__ import annotations

from omni_toolbox.codegen.export import (
    EXPORT_KINDS,
    REALS,
    ExportResult,
    check_prefix,
    export_controller,
)
from omni_toolbox.codegen.fixed.checks.verify import verify_fixed
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.codegen.generate import count_operations
from omni_toolbox.codegen.verify import (
    B2B_LIMITS,
    SIL_LIMITS,
    VerificationReport,
    verify_export,
    verify_precisions,
)

__all__ = [
    "B2B_LIMITS",
    "EXPORT_KINDS",
    "REALS",
    "SIL_LIMITS",
    "ExportResult",
    "VerificationReport",
    "check_prefix",
    "count_operations",
    "export_controller",
    "export_fixed",
    "verify_export",
    "verify_fixed",
    "verify_precisions",
]
