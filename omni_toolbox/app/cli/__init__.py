"""The ``omni-toolbox`` command line.

The CLI is thin: each subcommand lives in its own module of this package,
parses its options, calls one library function and prints. Subcommands are
imported only when invoked, so ``omni-toolbox --help`` stays fast and does not
import SymPy, CasADi or python-control.

Every :class:`~omni_toolbox.exceptions.OmniToolboxError` (bad file, bad value,
infeasible spec) becomes a one-line ``error: ...`` on stderr and exit status 2,
as do click's own usage errors and an ``OSError`` on a path the user gave (an
unwritable output directory, say). Messages are always one line.

Python warnings raised while a command runs (numpy's ``RuntimeWarning``, say)
are not printed in Python's two-line form: after a successful command each
distinct one is a ``warning: ...`` line; after a failure the error says it all.
A closed pipe on stdout (``omni-toolbox robot | head -2``) ends the command
quietly with status 0. Ctrl-C and SIGTERM stop a command with one line and
status 130 or 143; what it was writing is left as it was (``app.outputs``).

How a signal stops a command (:func:`main`, :mod:`.gate`): the handler raises
:class:`KeyboardInterrupt` (SIGINT) or :class:`Terminated` (SIGTERM) in the main
thread, except while CasADi's bindings are running (a frame of the ``casadi``
package on the stack). An exception raised there is cleared by its C++ code
(the command ran on and said PASSED) or turned into a ``SystemError`` or
``NotImplementedError`` (a traceback), so the signal is recorded and raised at
the first line run by the frame that called the bindings, once they have
returned (a trace function on that frame alone), with a retry every 20 ms should
that frame run no other line. A command that is still running
:data:`STOP_WITHIN` s after the first signal (an exception swallowed by a
library, a clean-up that hangs) prints the same one line and exits with the same
status at once. That deadline is a thread, so it runs once a C call holding
Python's lock returns (CasADi's longest take about 0.5 s); C code that never
returns is beyond it. Any exception that ends a command after a signal
was received, and a command that returns after one, give the same line and status.
Before :func:`main` runs (the imports of click, NumPy, a subcommand's CasADi), the
program's start has already made SIGINT and SIGTERM print that line and exit at once
(:mod:`omni_toolbox._startup`, imported first by this module).
"""

from __future__ import annotations

# First: Ctrl-C and SIGTERM while the imports below run (omni_toolbox._startup).
import omni_toolbox._startup  # noqa: F401

# isort: split
import contextlib
import importlib
import importlib.util
import os
import signal
import sys
import threading
import warnings
from typing import Any

import click

from omni_toolbox.app.cli.gate import (
    GATE,
    STOP_WITHIN,
    Interrupted,
    InterruptedBySigint,
    InterruptedBySigterm,
    Terminated,
    exit_now,
    signalled,
)
from omni_toolbox.exceptions import OmniToolboxError

__all__ = ["STOP_WITHIN", "Terminated", "cli", "main", "one_line"]

# name -> (module under omni_toolbox.app.cli, one-line help). The order is the
# pipeline's: parameters -> derivation -> design -> simulation -> C code.
_COMMANDS: dict[str, tuple[str, str]] = {
    "robot": ("robot", "Show a robot's parameters and its numeric model, eq. (9)."),
    "derive": ("derive", "Derive eqs. (1)-(9) and the ISMC law symbolically; check them."),
    "tune": ("tune", "Tune PD/PID gains and switching bounds with python-control."),
    "simulate": ("simulate", "Simulate PID, ISMC or SMC on the paper's scenarios."),
    "export": ("export", "Generate C code of the control law with CasADi; verify it."),
    "design": ("design", "Run the whole pipeline: derive, tune, simulate, export, report."),
    "robustness": ("robustness", "Monte Carlo robustness campaign over the uncertainty box."),
    "excite": ("excite", "Design a voltage profile that excites every axis, for identify."),
    "play": ("play", "Play a voltage profile open loop on the simulated robot; log it."),
    "identify": ("identify", "Identify the robot from logs: parameters, 95 % CIs, a box."),
    "app": ("app", "Serve the live design page on 127.0.0.1: tune, certified, in the browser."),
}


class _UserError(click.ClickException):
    """A user-input error: one line on stderr, exit status 2."""

    exit_code = 2

    def show(self, file: Any = None) -> None:
        click.echo(f"error: {one_line(self.format_message())}", err=True)


def one_line(message: str) -> str:
    """``message`` on one line: blank lines dropped, the others joined.

    A line ending in ``:`` or ``,`` (a list that click spreads over lines) runs
    on with a space; other lines are separated by ``"; "``.
    """
    text = ""
    for line in (part.strip() for part in message.splitlines()):
        if not line:
            continue
        if text:
            text += " " if text.endswith((":", ",")) else "; "
        text += line
    return text


def _quiet_stdout() -> None:
    """After a closed pipe: send what is still buffered for stdout nowhere, not to an error."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def _numerical(error: Exception) -> bool:
    """An overflow, a division by zero or a singular matrix (numpy's, if numpy is loaded)."""
    numpy = sys.modules.get("numpy")
    singular = numpy is not None and isinstance(error, numpy.linalg.LinAlgError)
    return singular or isinstance(error, ArithmeticError)


class _LazyGroup(click.Group):
    """A group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return [name for name, (module, _) in _COMMANDS.items() if _module_exists(module)]

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in _COMMANDS or not _module_exists(_COMMANDS[cmd_name][0]):
            return None
        module = importlib.import_module(f"omni_toolbox.app.cli.{_COMMANDS[cmd_name][0]}")
        command: click.Command = module.command
        return command

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # Listing the commands needs only their help lines, not their imports.
        rows = [(name, _COMMANDS[name][1]) for name in self.list_commands(ctx)]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)

    def invoke(self, ctx: click.Context) -> Any:
        with warnings.catch_warnings(record=True) as caught:
            try:
                result = signalled(super().invoke, ctx)
            except Interrupted:
                raise
            except KeyboardInterrupt as interrupt:
                if isinstance(interrupt, Terminated):
                    raise InterruptedBySigterm() from None
                raise InterruptedBySigint() from None
            except BrokenPipeError:
                _quiet_stdout()
                raise click.exceptions.Exit(0) from None
            except OmniToolboxError as error:
                raise _UserError(str(error)) from None
            except OSError as error:
                # A path the user gave cannot be read or written (or a scheduler not reached).
                where = f"{error.filename}: " if error.filename else ""
                raise _UserError(f"{where}{error.strerror or error}") from None
            except click.UsageError as error:
                # One line, not click's usage block: name the command and where help is.
                where = error.ctx.command_path if error.ctx else "omni-toolbox"
                raise _UserError(f"{error.format_message()} (see '{where} --help')") from None
            except Exception as error:
                if not _numerical(error):
                    raise
                # Validation should have refused the input that led here; say so in one line.
                raise _UserError(
                    f"a computation failed on these inputs ({type(error).__name__}: {error}); "
                    "a value is likely out of the range the model can handle"
                ) from None
        for message in dict.fromkeys(one_line(str(w.message)) for w in caught):
            click.echo(f"warning: {message}", err=True)
        return result


def _module_exists(module: str) -> bool:
    return importlib.util.find_spec(f"omni_toolbox.app.cli.{module}") is not None


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="omni-toolbox")
def cli() -> None:
    """omni-toolbox: integral sliding mode control design for omnidirectional robots.

    Built from Kao, Chiou and Ho, "Integral Sliding Mode Control for Trajectory
    Tracking Control of an Omnidirectional Mobile Robot" (ASCC 2011).
    """


_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``omni-toolbox`` console script.

    SIGINT and SIGTERM are handled by :class:`SignalGate` while the command runs
    (module docstring): :class:`KeyboardInterrupt` or :class:`Terminated` in the
    main thread, so that a campaign stops its workers and writes nothing more,
    raised outside CasADi's bindings, and exit 130 or 143 within :data:`STOP_WITHIN` s
    (and the longest C++ call of CasADi, which holds Python's lock: about 0.5 s).
    """
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = {number: signal.getsignal(number) for number in _SIGNALS}
    if in_main_thread:
        GATE.activate()
        for number in _SIGNALS:
            signal.signal(number, GATE.handle)
    try:
        cli.main(args=argv, prog_name="omni-toolbox")
    except SystemExit as done:
        if in_main_thread and GATE.received is not None and isinstance(done.code, int):
            exit_now(done.code)  # interrupted: the line is said, nothing is left to do
        raise
    finally:
        if in_main_thread:
            interrupted = GATE.received is not None
            GATE.deactivate(interrupted=interrupted)
            for number, handler in previous.items():
                # After an interruption the process is ending: the inactive gate stays, so a
                # retry already tripped (or a second Ctrl-C) is not a KeyboardInterrupt at exit.
                # A handler installed outside Python (None) cannot be put back either.
                if handler is not None and not interrupted:
                    signal.signal(number, handler)
