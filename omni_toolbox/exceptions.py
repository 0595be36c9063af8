"""Errors raised by omni-toolbox.

Every error subclasses a built-in exception, so callers may catch either the
specific class or the built-in one (``except ValueError`` catches a bad robot
file). All of them also derive from :class:`OmniToolboxError`, which the command
line turns into a one-line message and exit status 2.
"""

from __future__ import annotations

__all__ = [
    "DesignError",
    "InputFileError",
    "LogError",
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


class TrajectoryError(OmniToolboxError, ValueError):
    """A reference trajectory is ill-defined (non-increasing time, NaN, missing column)."""


class SpecError(OmniToolboxError, ValueError):
    """A design specification cannot be met (e.g. by the sample rate)."""


class DesignError(OmniToolboxError, ValueError):
    """A design step failed for a reason the user can act on."""


class LogError(OmniToolboxError, ValueError):
    """A logged run cannot be used for identification (bad columns, time, values or excitation)."""
