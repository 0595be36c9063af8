"""``omni_toolbox.cli``: the earlier home of the command line, kept as an alias.

The command line lives in :mod:`omni_toolbox.app.cli`. Console scripts
installed before it moved name ``omni_toolbox.cli:main``, and scripts may
import ``cli`` or ``main`` from here; both are the objects of
:mod:`omni_toolbox.app.cli`, not copies. New code imports
:mod:`omni_toolbox.app.cli` (and a command's module from there, e.g.
``omni_toolbox.app.cli.derive``). This module belongs to the application
layer, like the package it forwards to.
"""

from __future__ import annotations

from omni_toolbox.app.cli import cli, main

__all__ = ["cli", "main"]
