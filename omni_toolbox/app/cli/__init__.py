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

How a signal stops a command (:func:`main`): the handler raises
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
import _thread
import contextlib
import importlib
import importlib.util
import os
import signal
import sys
import threading
import warnings
from types import FrameType
from typing import Any

import click

from omni_toolbox.exceptions import OmniToolboxError

__all__ = ["STOP_WITHIN", "Terminated", "cli", "main", "one_line"]

STOP_WITHIN = 1.2
"""Seconds after the first SIGINT or SIGTERM within which a command has stopped (:func:`main`).

The deadline's thread needs Python's lock, which a C++ call of CasADi may hold for
up to about 0.5 s (measured on 2 loaded cores): 1.2 s keeps the whole under 2 s.
"""

_RETRY = 0.02
"""Seconds between attempts to raise a signal received while CasADi's bindings ran."""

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


class _Interrupted(click.ClickException):
    """Ctrl-C or SIGTERM: one line on stderr, status 128 + the signal number.

    ``exit_code`` is a class variable of click's exceptions, so each signal has its
    own subclass (:data:`_INTERRUPTED`) rather than an instance attribute.
    """

    signal_number = signal.SIGINT

    def __init__(self) -> None:
        name = signal.Signals(self.signal_number).name
        super().__init__(f"interrupted by {name}; nothing more was written")

    def show(self, file: Any = None) -> None:
        if _GATE.claim_message():  # not when the deadline already said it (_SignalGate)
            click.echo(f"error: {self.format_message()}", err=True)


class _InterruptedBySigint(_Interrupted):
    signal_number = signal.SIGINT
    exit_code = 128 + signal.SIGINT


class _InterruptedBySigterm(_Interrupted):
    signal_number = signal.SIGTERM
    exit_code = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """Raised in the main thread on SIGTERM (:func:`main`), so work stops as on Ctrl-C."""


_INTERRUPTED: dict[int, type[_Interrupted]] = {
    signal.SIGINT: _InterruptedBySigint,
    signal.SIGTERM: _InterruptedBySigterm,
}


def _in_bindings(frame: FrameType | None) -> tuple[bool, FrameType | None]:
    """Whether ``frame`` or a caller is CasADi's Python code or a finalizer; and who called it.

    An exception raised there may be cleared by C++ code or turned into another
    (``SystemError``, ``NotImplementedError``); a finalizer (``__del__``) only
    prints it. The second item is the frame that called the outermost such frame
    (None when there is none): the first place where raising is safe again.
    CasADi's package directory is looked up once it is imported.
    """
    casadi = sys.modules.get("casadi")
    origin = getattr(casadi, "__file__", None)
    root = os.path.dirname(origin) + os.sep if origin else None
    inside, caller = False, None
    while frame is not None:
        code = frame.f_code
        if code.co_name == "__del__" or (root is not None and code.co_filename.startswith(root)):
            inside, caller = True, frame.f_back
        frame = frame.f_back
    return inside, caller


def _no_trace(frame: FrameType, event: str, arg: object) -> None:
    """The global trace function while a caller frame is armed: trace no new frame."""


class _SignalGate:
    """The SIGINT and SIGTERM handler of a command run by :func:`main` (module docstring).

    ``received`` is the first signal's number, or None. The first signal also
    starts the deadline: a daemon thread that, :data:`STOP_WITHIN` s later, says
    the one line (unless it was said), stops the command's worker processes and
    ends the process with ``os._exit``. The signal is seen by a watcher thread
    reading the wakeup pipe (:func:`signal.set_wakeup_fd`), which the C handler
    writes to even while the main thread runs C code, so the deadline starts from
    the signal, not from when the main thread next runs Python.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._finished = threading.Event()
        self._wakeup: tuple[int, int] | None = None
        self._previous_wakeup = -1
        self.reset()

    def reset(self) -> None:
        """Forget any signal: a new command starts (:func:`main`)."""
        self.received: int | None = None
        self._raised = False
        self._armed = False
        self._said = False
        self._active = False
        self._finished.clear()

    def activate(self) -> None:
        """Handle signals from now on (in the main thread, with the handlers installed)."""
        self.reset()
        self._active = True
        read, write = os.pipe()
        os.set_blocking(write, False)
        try:
            self._previous_wakeup = signal.set_wakeup_fd(write, warn_on_full_buffer=False)
        except (ValueError, OSError):  # pragma: no cover - not the main thread, or no pipes
            os.close(read)
            os.close(write)
            return
        self._wakeup = (read, write)
        threading.Thread(target=self._watch, args=(read,), name="signals", daemon=True).start()
        if not _GATE_FORKS:
            # A forked worker's signals are its own, not a stop of the command.
            os.register_at_fork(after_in_child=_forget_wakeup)
            _GATE_FORKS.append(True)

    def deactivate(self, *, interrupted: bool) -> None:
        """The command has ended; keep the deadline running through an interrupted exit."""
        with self._lock:
            self._active = False  # no retry after this (_retry holds the lock)
        if not interrupted:
            self._finished.set()
        if self._wakeup is not None:
            with contextlib.suppress(ValueError, OSError):
                signal.set_wakeup_fd(self._previous_wakeup)
            os.close(self._wakeup[1])  # the watcher reads the end of the pipe and stops
            self._wakeup = None

    def interrupted(self) -> _Interrupted:
        """The exception that ends a command after the first signal received."""
        number = signal.SIGINT if self.received is None else self.received
        return _INTERRUPTED.get(number, _InterruptedBySigint)()

    def claim_message(self) -> bool:
        """True once: whoever gets it prints the interruption's line."""
        with self._lock:
            said, self._said = self._said, True
        return not said

    def handle(self, number: int, frame: FrameType | None) -> None:
        """The signal handler: record, then raise now or as soon as CasADi has returned."""
        self._note(number)
        if self._raised or not self._active:
            return  # already stopping: let the clean-up run
        inside, caller = _in_bindings(frame)
        if inside:
            if caller is not None:
                self._arm(caller)
            retry = threading.Timer(_RETRY, self._retry)  # in case the caller runs no line
            retry.daemon = True
            retry.start()
            return
        self._raise()

    def _raise(self) -> None:
        self._raised = True
        if self._armed:
            sys.settrace(None)  # another tracer (a debugger, coverage) is left alone otherwise
        raise Terminated() if self.received == signal.SIGTERM else KeyboardInterrupt()

    def _arm(self, caller: FrameType) -> None:
        """Raise at the next line ``caller`` runs: the moment CasADi's call has returned.

        A trace function on that frame alone (the global one traces nothing new), so
        the interruption comes at once rather than at the next retry that happens to
        find the main thread outside CasADi (loops of small CasADi calls made that
        take a second).
        """

        def trace(frame: FrameType, event: str, arg: object) -> Any:
            if self._raised or not self._active:
                return None
            if event == "line":
                self._raise()
            if event == "return" and frame.f_back is not None:
                # A lambda returns without another line: raise in the frame it returns to.
                inside, caller = _in_bindings(frame.f_back)
                target = caller if inside else frame.f_back
                if target is not None:
                    self._arm(target)
            return trace

        caller.f_trace = trace
        caller.f_trace_lines = True
        if not self._armed:
            sys.settrace(_no_trace)
            self._armed = True

    def _note(self, number: int) -> None:
        """Record the first signal and start its deadline (from the handler or the watcher)."""
        with self._lock:
            if self.received is not None or not self._active:
                return
            self.received = number
        threading.Thread(target=self._deadline, name="deadline", daemon=True).start()

    def _watch(self, read: int) -> None:
        """Read the wakeup pipe: each byte is the number of a signal just received."""
        try:
            while data := os.read(read, 64):
                for number in data:
                    if number in _INTERRUPTED:
                        self._note(number)
        except OSError:  # pragma: no cover - the pipe closed under the read
            pass
        finally:
            with contextlib.suppress(OSError):
                os.close(read)

    def _retry(self) -> None:
        with self._lock:
            if self._active and not self._raised and self.received is not None:
                _thread.interrupt_main(signal.Signals(self.received))

    def _deadline(self) -> None:
        if self._finished.wait(STOP_WITHIN) or self.received is None:
            return
        if self.claim_message():
            message = self.interrupted().format_message()
            with contextlib.suppress(OSError):
                os.write(2, f"error: {message}\n".encode())
        _exit_now(128 + self.received, flush=False)


def _exit_now(status: int, *, flush: bool = True) -> None:
    """End the process with ``status`` now, without the interpreter's finalisation.

    After an interruption the command has said its line; freeing CasADi's graphs
    and the modules at exit can take a second, during which no thread runs.
    Buffered output is flushed (not from the deadline's thread: the main thread
    may hold a stream's lock) and worker processes (a campaign's) stopped first.
    """
    for stream in (sys.stdout, sys.stderr) if flush else ():
        with contextlib.suppress(Exception):
            stream.flush()
    multiprocessing = sys.modules.get("multiprocessing")
    if multiprocessing is not None:
        with contextlib.suppress(Exception):
            for child in multiprocessing.active_children():
                child.terminate()
    os._exit(status)


_GATE = _SignalGate()
_GATE_FORKS: list[bool] = []  # whether _forget_wakeup is registered for forks


def _forget_wakeup() -> None:
    """In a forked child: its signals are its own, with Python's default handlers.

    The child stops writing to the command's wakeup pipe, and Ctrl-C and SIGTERM
    act in it as in any process (``terminate()`` ends a worker).
    """
    with contextlib.suppress(ValueError, OSError):
        signal.set_wakeup_fd(-1)
        for number, default in (
            (signal.SIGINT, signal.default_int_handler),
            (signal.SIGTERM, signal.SIG_DFL),
        ):
            if signal.getsignal(number) == _GATE.handle:
                signal.signal(number, default)
    _GATE.reset()


def _signalled(run: Any, ctx: click.Context) -> Any:
    """``run(ctx)``; whatever ends it after a signal, or its return, is the interruption."""
    try:
        result = run(ctx)
    except (Exception, KeyboardInterrupt, SystemExit):
        if _GATE.received is not None:
            raise _GATE.interrupted() from None
        raise
    if _GATE.received is not None:
        # A library swallowed the interruption: what the command printed is not a whole run.
        raise _GATE.interrupted()
    return result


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
                result = _signalled(super().invoke, ctx)
            except _Interrupted:
                raise
            except KeyboardInterrupt as interrupt:
                if isinstance(interrupt, Terminated):
                    raise _InterruptedBySigterm() from None
                raise _InterruptedBySigint() from None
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

    SIGINT and SIGTERM are handled by :class:`_SignalGate` while the command runs
    (module docstring): :class:`KeyboardInterrupt` or :class:`Terminated` in the
    main thread, so that a campaign stops its workers and writes nothing more,
    raised outside CasADi's bindings, and exit 130 or 143 within :data:`STOP_WITHIN` s
    (and the longest C++ call of CasADi, which holds Python's lock: about 0.5 s).
    """
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = {number: signal.getsignal(number) for number in _SIGNALS}
    if in_main_thread:
        _GATE.activate()
        for number in _SIGNALS:
            signal.signal(number, _GATE.handle)
    try:
        cli.main(args=argv, prog_name="omni-toolbox")
    except SystemExit as done:
        if in_main_thread and _GATE.received is not None and isinstance(done.code, int):
            _exit_now(done.code)  # interrupted: the line is said, nothing is left to do
        raise
    finally:
        if in_main_thread:
            interrupted = _GATE.received is not None
            _GATE.deactivate(interrupted=interrupted)
            for number, handler in previous.items():
                # After an interruption the process is ending: the inactive gate stays, so a
                # retry already tripped (or a second Ctrl-C) is not a KeyboardInterrupt at exit.
                # A handler installed outside Python (None) cannot be put back either.
                if handler is not None and not interrupted:
                    signal.signal(number, handler)
