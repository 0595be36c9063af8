"""Errors raised by omni-toolbox.

Every error subclasses a built-in exception, so callers may catch either the
specific class or the built-in one (``except ValueError`` catches a bad robot
file). All of them also derive from :class:`OmniToolboxError`, which the command
line turns into a one-line message and exit status 2.
"""

from __future__ import annotations

__all__ = [
    "CallOrderError",
    "CompileError",
    "DesignError",
    "FixedPointError",
    "GeneratedCodeError",
    "InputFileError",
    "LayoutWarning",
    "LogError",
    "NotApplicableError",
    "OmniToolboxError",
    "OutputConflictError",
    "OutputPathError",
    "ParameterError",
    "ParameterTypeError",
    "ProofError",
    "ShapeError",
    "SpecError",
    "ToolchainError",
    "TrajectoryError",
    "WorkLimitError",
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


class ShapeError(OmniToolboxError, ValueError):
    """Arrays, matrices or wheel counts that do not fit together (sizes, not values)."""


class CallOrderError(OmniToolboxError, RuntimeError):
    """A method was called before the step it depends on (e.g. a result before a run)."""


class NotApplicableError(OmniToolboxError, ValueError):
    """An analysis was asked of a layout or model it does not hold for.

    For example the closed forms of eq. (9) of a layout whose wheels are not
    120 deg apart, or a symbolic model compared with a robot of another layout.
    """


class ProofError(OmniToolboxError, AssertionError):
    """A symbolic identity failed; the message names the equation and the non-zero residual.

    An :class:`AssertionError` too: a failed proof means the derivation does not
    establish the paper's equation.

    Attributes
    ----------
    equation : int
        The paper's number of the equation the identity belongs to.
    statement : str
        The identity that failed.
    residual : object
        What should have been zero (a SymPy expression: the first non-zero entry of a matrix).
    """

    def __init__(self, equation: int, statement: str, residual: object) -> None:
        self.equation = equation
        self.statement = statement
        self.residual = residual
        super().__init__(
            f"({equation}) {statement} fails: residual {residual}"
        )  # str of SymPy is sstr


class LayoutWarning(UserWarning):
    """A wheel layout is valid but poorly conditioned (``B_k`` close to singular)."""


class GeneratedCodeError(OmniToolboxError, RuntimeError):
    """CasADi's generated C is not in the form the exporter post-processes.

    Seen only with a CasADi version whose code generator prints differently;
    the message names the construct that was not found.
    """


class OutputPathError(OmniToolboxError, ValueError):
    """An output path cannot be used: it is an input, a device, unwritable, or given twice."""


class OutputConflictError(OmniToolboxError, FileExistsError):
    """An output would replace a file the toolbox did not write, or one changed since."""


class WorkLimitError(OmniToolboxError, ValueError):
    """A requested amount of work exceeds a documented bound or this machine's memory."""


class ToolchainError(OmniToolboxError, RuntimeError):
    """A firmware tool (cross compiler, emulator) is missing, failed or timed out."""


class FixedPointError(OmniToolboxError, ValueError):
    """A law cannot be lowered to fixed point (an operation or range it does not support)."""


class LogError(OmniToolboxError, ValueError):
    """A logged run cannot be used for identification (bad columns, time, values or excitation)."""
