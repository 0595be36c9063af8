"""Errors raised by omni-toolbox.

Every error subclasses a built-in exception, so callers may catch either the
specific class or the built-in one (``except ValueError`` catches a bad robot
file). All of them also derive from :class:`OmniToolboxError`, which the command
line turns into a one-line message and exit status 2.
"""

from __future__ import annotations

__all__ = [
    "CompileError",
    "DesignError",
    "GeneratedCodeError",
    "InputFileError",
    "LayoutWarning",
    "OmniToolboxError",
    "ParameterError",
    "ParameterTypeError",
    "SpecError",
    "TrajectoryError",
]


class OmniToolboxError(Exception):
    """Base class of every error that is the user's input, not a bug."""


class ParameterError(OmniToolboxError, ValueError):
    """A robot parameter has a value outside its allowed range."""


class ParameterTypeError(OmniToolboxError, TypeError):
    """A robot parameter has the wrong type."""


class InputFileError(OmniToolboxError, ValueError):
    """A file given by the user is malformed (bad TOML, unknown key, bad CSV row)."""


class TrajectoryError(ParameterError):
    """A reference trajectory is ill-defined (non-increasing time, NaN, missing column)."""


class SpecError(OmniToolboxError, ValueError):
    """A design specification cannot be met (e.g. by the sample rate)."""


class DesignError(OmniToolboxError, ValueError):
    """A design step failed for a reason the user can act on."""


class CompileError(OmniToolboxError, RuntimeError):
    """The system C compiler failed or is missing, or a compiled library failed to run."""


class LayoutWarning(UserWarning):
    """A wheel layout is valid but poorly conditioned (``B_k`` close to singular)."""


class GeneratedCodeError(OmniToolboxError, RuntimeError):
    """CasADi's generated C is not in the form the exporter post-processes.

    Seen only with a CasADi version whose code generator prints differently;
    the message names the construct that was not found.
    """
