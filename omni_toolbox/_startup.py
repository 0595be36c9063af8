"""Signals at the start of the ``omni-toolbox`` program, before its command line runs.

Ctrl-C or SIGTERM while the program imports (NumPy, click, a subcommand's CasADi)
would print a ``KeyboardInterrupt`` traceback or end the process without a word.
:func:`install` makes either one print the command's one line
(``error: interrupted by SIGINT; nothing more was written``) and exit with
status 130 or 143 at once; nothing has been written yet.
:func:`omni_toolbox.app.cli.main` replaces these handlers by its own once it runs.

Only the program's own start installs them (:func:`is_entry_point`: the console
script ``omni-toolbox`` or ``python -m omni_toolbox``), never a library import
(a test, a notebook). Standard library only, so that it can run first.
"""

from __future__ import annotations

import os
import signal
import sys

__all__ = ["install", "is_entry_point"]


def _stop_at_once(number: int, frame: object) -> None:
    """The handler: the one line, then exit 128 + the signal's number."""
    name = signal.Signals(number).name
    os.write(2, f"error: interrupted by {name}; nothing more was written\n".encode())
    os._exit(128 + number)


def is_entry_point() -> bool:
    """Whether this process is the ``omni-toolbox`` program starting.

    The console script (``sys.argv[0]`` named ``omni-toolbox``) or ``python -m
    omni_toolbox`` (``sys.orig_argv``: while the package is imported for ``-m``,
    ``sys.argv[0]`` is still ``"-m"``; once ``__main__`` runs, its spec names it). Not a
    worker process that multiprocessing spawned for it (``--multiprocessing-fork``: it
    copies the program's ``sys.argv``, but its parent handles the signals).
    """
    if "--multiprocessing-fork" in getattr(sys, "orig_argv", ()):
        return False
    if sys.argv and os.path.basename(sys.argv[0]) == "omni-toolbox":
        return True
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    if spec is not None and spec.name == "omni_toolbox.__main__":
        return True
    arguments = iter(list(getattr(sys, "orig_argv", ()))[1:])
    for argument in arguments:
        if argument == "-m":
            return next(arguments, None) == "omni_toolbox"
        if argument.startswith("-m"):
            return argument == "-momni_toolbox"
        if argument in ("-X", "-W", "--check-hash-based-pycs"):
            next(arguments, None)  # the option's value
        elif argument.startswith("-c") or not argument.startswith("-"):
            return False  # -c's code or a script: not the module
    return False


def install() -> None:
    """The handlers of SIGINT and SIGTERM, if this is the program starting (module docstring)."""
    if not is_entry_point() or not hasattr(signal, "SIGTERM"):
        return
    for number in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(number) in (signal.default_int_handler, signal.SIG_DFL):
            signal.signal(number, _stop_at_once)


install()
