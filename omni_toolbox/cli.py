"""``omni_toolbox.cli``: the earlier home of the command line, kept as an alias.

The command line lives in :mod:`omni_toolbox.app.cli`. Console scripts
installed before it moved name ``omni_toolbox.cli:main``, and scripts may
import ``cli`` or ``main`` from here, or a command's module
(``omni_toolbox.cli.derive``): :data:`__path__` makes this module a package
whose submodules are the files of ``omni_toolbox/app/cli``, loaded under the
old name. New code imports :mod:`omni_toolbox.app.cli`. This module belongs to
the application layer, like the package it forwards to.
"""

from __future__ import annotations

from pathlib import Path

from omni_toolbox.app.cli import cli, main

__all__ = ["cli", "main"]

__path__ = [str(Path(__file__).resolve().parent / "app" / "cli")]
