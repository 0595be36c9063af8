"""How a signal stops a command of the ``omni-toolbox`` program (see :mod:`omni_toolbox.app.cli`).

:class:`SignalGate` is the SIGINT/SIGTERM handler :func:`~omni_toolbox.app.cli.main`
installs while a command runs: :class:`KeyboardInterrupt` or :class:`Terminated` in the
main thread, held back while CasADi's bindings run and raised at the first line of the
frame that called them, and a deadline thread that ends the process :data:`STOP_WITHIN` s
after the first signal. :func:`signalled` runs a command under it; :class:`Interrupted`
is the one line and status 130/143 it ends with.
"""

from __future__ import annotations

import _thread
import contextlib
import os
import signal
import sys
import threading
from types import FrameType
from typing import Any

import click

__all__ = [
    "GATE",
    "STOP_WITHIN",
    "Interrupted",
    "InterruptedBySigint",
    "InterruptedBySigterm",
    "SignalGate",
    "Terminated",
    "exit_now",
    "signalled",
]

STOP_WITHIN = 1.2
"""Seconds after the first SIGINT or SIGTERM within which a command has stopped (:func:`main`).

The deadline's thread needs Python's lock, which a C++ call of CasADi may hold for
up to about 0.5 s (measured on 2 loaded cores): 1.2 s keeps the whole under 2 s.
"""

_RETRY = 0.02
"""Seconds between attempts to raise a signal received while CasADi's bindings ran."""


class Interrupted(click.ClickException):
    """Ctrl-C or SIGTERM: one line on stderr, status 128 + the signal number.

    ``exit_code`` is a class variable of click's exceptions, so each signal has its
    own subclass (:data:`_INTERRUPTED`) rather than an instance attribute.
    """

    signal_number = signal.SIGINT

    def __init__(self) -> None:
        name = signal.Signals(self.signal_number).name
        super().__init__(f"interrupted by {name}; nothing more was written")

    def show(self, file: Any = None) -> None:
        if GATE.claim_message():  # not when the deadline already said it (SignalGate)
            click.echo(f"error: {self.format_message()}", err=True)


class InterruptedBySigint(Interrupted):
    signal_number = signal.SIGINT
    exit_code = 128 + signal.SIGINT


class InterruptedBySigterm(Interrupted):
    signal_number = signal.SIGTERM
    exit_code = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """Raised in the main thread on SIGTERM (:func:`main`), so work stops as on Ctrl-C."""


_INTERRUPTED: dict[int, type[Interrupted]] = {
    signal.SIGINT: InterruptedBySigint,
    signal.SIGTERM: InterruptedBySigterm,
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


class SignalGate:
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
        if not GATE_FORKS:
            # A forked worker's signals are its own, not a stop of the command.
            os.register_at_fork(after_in_child=_forget_wakeup)
            GATE_FORKS.append(True)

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

    def interrupted(self) -> Interrupted:
        """The exception that ends a command after the first signal received."""
        number = signal.SIGINT if self.received is None else self.received
        return _INTERRUPTED.get(number, InterruptedBySigint)()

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
        exit_now(128 + self.received, flush=False)


def exit_now(status: int, *, flush: bool = True) -> None:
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


GATE = SignalGate()
GATE_FORKS: list[bool] = []  # whether _forget_wakeup is registered for forks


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
            if signal.getsignal(number) == GATE.handle:
                signal.signal(number, default)
    GATE.reset()


def signalled(run: Any, ctx: click.Context) -> Any:
    """``run(ctx)``; whatever ends it after a signal, or its return, is the interruption."""
    try:
        result = run(ctx)
    except (Exception, KeyboardInterrupt, SystemExit):
        if GATE.received is not None:
            raise GATE.interrupted() from None
        raise
    if GATE.received is not None:
        # A library swallowed the interruption: what the command printed is not a whole run.
        raise GATE.interrupted()
    return result
