"""Write the C export of a controller: :func:`export_controller` -> :class:`ExportResult`.

Layout of the export directory (``api = <prefix>_<kind>``)::

    <out>/
      <api>.h           the documented API (the only header a firmware build needs)
      <api>.c           CasADi's generated law + the stateful wrapper, one translation unit
      Makefile          make: lib<api>.a and example/example; make check runs the example
      CMakeLists.txt    the same for CMake (also usable with add_subdirectory)
      example/main.c    the controller closing the loop on the nominal plant of eq. (9)

Only the first two files go into a firmware project. One controller per directory
(the build files name it).
"""

from __future__ import annotations

import importlib.metadata
import keyword
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from omni_toolbox import controllers
from omni_toolbox.codegen.buildfiles import cmake_text, makefile_text
from omni_toolbox.codegen.example import example_text
from omni_toolbox.codegen.generate import ExportKind, Real, casadi_source, export_functions
from omni_toolbox.codegen.header import header_text
from omni_toolbox.codegen.spec import ApiSpec
from omni_toolbox.codegen.wrapper import source_text
from omni_toolbox.exceptions import InputFileError, ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.scenarios import SCENARIOS

if TYPE_CHECKING:
    import casadi

__all__ = [
    "EXPORT_KINDS",
    "MAX_EXTERNAL_NAME",
    "REALS",
    "ExportResult",
    "check_external_names",
    "check_prefix",
    "export_controller",
    "external_names",
]

EXPORT_KINDS: tuple[ExportKind, ...] = controllers.names(exportable=True)
"""The controllers ``export`` writes to C: the registry's ``exportable`` ones."""
REALS: tuple[Real, ...] = ("double", "float")

_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_C_KEYWORDS = frozenset(
    [
        "auto",
        "break",
        "case",
        "char",
        "const",
        "continue",
        "default",
        "do",
        "double",
        "else",
        "enum",
        "extern",
        "float",
        "for",
        "goto",
        "if",
        "inline",
        "int",
        "long",
        "register",
        "restrict",
        "return",
        "short",
        "signed",
        "sizeof",
        "static",
        "struct",
        "switch",
        "typedef",
        "union",
        "unsigned",
        "void",
        "volatile",
        "while",
        "_Bool",
        "_Complex",
        "_Imaginary",
    ]
)


def check_prefix(prefix: object) -> str:
    """``prefix`` if it makes valid C and CasADi names: a letter, then letters, digits, ``_``."""
    if (
        not isinstance(prefix, str)
        or not _IDENTIFIER.fullmatch(prefix)
        or "__" in prefix
        or prefix.endswith("_")
        or prefix in _C_KEYWORDS
        or keyword.iskeyword(prefix)
        or prefix.lower().startswith("casadi")
    ):
        raise ParameterError(
            f"prefix must be a C identifier (a letter, then letters, digits or single '_', "
            f"not a keyword, not starting with 'casadi'), got {prefix!r}"
        )
    return prefix


MAX_EXTERNAL_NAME = 31
"""Longest external C name an export defines: C99 (5.2.4.1) promises 31 significant
initial characters of an external identifier, so a longer one may clash at link time."""


def external_names(prefix: str, kind: str, *, parametric: bool) -> tuple[str, ...]:
    """The external C names an export of ``kind`` defines (every real type alike).

    ``<prefix>_<kind>_step`` and ``_reset``, and ``_set_parameters`` with run-time
    parameters; the rest of the C (CasADi's functions, tables) is ``static``.
    """
    api = f"{prefix}_{kind}"
    names = (f"{api}_step", f"{api}_reset")
    return (*names, f"{api}_set_parameters") if parametric else names


def check_external_names(prefix: str, kind: str, *, parametric: bool) -> None:
    """Refuse a ``prefix`` that makes an external C name longer than :data:`MAX_EXTERNAL_NAME`.

    Raises
    ------
    ParameterError
        Led by ``prefix`` (the CLI names it ``--prefix``): the value, the longest name and
        the longest prefix this export allows.
    """
    longest = max(external_names(prefix, kind, parametric=parametric), key=len)
    if len(longest) <= MAX_EXTERNAL_NAME:
        return
    allowed = MAX_EXTERNAL_NAME - (len(longest) - len(prefix))
    which = f"controller {kind}" + (" with run-time parameters" if parametric else "")
    raise ParameterError(
        f"prefix {prefix!r} ({len(prefix)} characters) makes the external C name {longest}"
        f" of {len(longest)} characters, above C99's {MAX_EXTERNAL_NAME}; expected at most"
        f" {allowed} characters for the {which}"
    )


@dataclass(frozen=True)
class ExportResult:
    """One exported controller.

    Attributes
    ----------
    directory : Path
        The export directory (layout in the module docstring).
    spec : ApiSpec
        What was generated: kind, prefix, real type, robot, gains, CasADi code.
    files : tuple of Path
        Every file written, header first.
    """

    directory: Path
    spec: ApiSpec
    files: tuple[Path, ...] = field(default=())

    @property
    def api(self) -> str:
        """``<prefix>_<kind>``, the stem of every C name."""
        return self.spec.api

    @property
    def header(self) -> Path:
        """``<api>.h``."""
        return self.directory / f"{self.api}.h"

    @property
    def source(self) -> Path:
        """``<api>.c``."""
        return self.directory / f"{self.api}.c"

    @property
    def law(self) -> casadi.Function:
        """The CasADi function printed as the law."""
        return self.spec.code.law


def _prepare(directory: Path) -> Path:
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise InputFileError(f"out directory {str(directory)!r} is a file; expected a directory")
    try:
        (directory / "example").mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InputFileError(
            f"out directory {str(directory)!r} cannot be created ({error.strerror})"
        ) from None
    return directory


def export_controller(
    robot: RobotParams,
    gains: Gains,
    out_dir: str | Path,
    *,
    kind: ExportKind = controllers.ISMC.name,
    prefix: str = "omni",
    real: Real = "double",
    parametric: bool = False,
    robot_source: str = "given RobotParams",
    gains_source: str = "given Gains",
) -> ExportResult:
    """Generate the C API of controller ``kind`` into ``out_dir``.

    Parameters
    ----------
    robot : RobotParams
        The nominal robot of eq. (35).
    gains : Gains
        Gains and ``T_s``.
    out_dir : path
        Created if missing; existing files of the same names are overwritten.
    kind : str
        One of :data:`EXPORT_KINDS`.
    prefix : str
        Stem of the C names: ``<prefix>_<kind>_step`` etc.; a C identifier.
    real : {"double", "float"}
        The C floating type throughout (API and arithmetic).
    parametric : bool
        False: gains and nominal model are constants in the code. True: they are
        read from ``st->p`` (order ``laws.LAW_PARAMETERS``).
    robot_source, gains_source : str
        Where robot and gains came from, written into the header.

    Raises
    ------
    ParameterError
        Bad ``kind``, ``prefix`` or ``real``.
    InputFileError
        ``out_dir`` is a file or cannot be created.
    """
    import casadi as ca

    if kind not in EXPORT_KINDS:
        raise ParameterError(f"controller must be one of {', '.join(EXPORT_KINDS)}, got {kind!r}")
    if real == "fixed":
        raise ParameterError(
            "real 'fixed' is written by omni_toolbox.codegen.fixed.export_fixed (integer C)"
        )
    if real not in REALS:
        raise ParameterError(f"real must be one of {', '.join(REALS)}, got {real!r}")
    prefix = check_prefix(prefix)
    check_external_names(prefix, kind, parametric=parametric)
    directory = _prepare(Path(out_dir))
    api = f"{prefix}_{kind}"
    functions = export_functions(kind, robot, gains, api=api, parametric=parametric)
    spec = ApiSpec(
        kind=kind,
        prefix=prefix,
        real=real,
        parametric=parametric,
        robot=robot,
        gains=gains,
        robot_source=robot_source,
        gains_source=gains_source,
        tool_version=importlib.metadata.version("omni-toolbox"),
        casadi_version=str(ca.__version__),  # type: ignore[attr-defined]
        code=casadi_source(functions, api=api, real=real),
    )
    line = SCENARIOS["line"]
    reference = line.trajectory.evaluate(0.0)
    texts = {
        f"{api}.h": header_text(spec),
        f"{api}.c": source_text(spec),
        "Makefile": makefile_text(spec),
        "CMakeLists.txt": cmake_text(spec),
        "example/main.c": example_text(
            spec,
            start=tuple(float(v) for v in reference.pose),
            velocity=tuple(float(v) for v in reference.velocity),
            initial_pose=line.initial_pose,
            duration=line.duration,
        ),
    }
    files = []
    for name, text in texts.items():
        path = directory / name
        path.write_text(text)
        files.append(path)
    return ExportResult(directory=directory, spec=spec, files=tuple(files))
