"""The live design page, ``omni-toolbox app``: a Bokeh server on 127.0.0.1.

Modules:

* :mod:`.inputs`: what the page's controls set (:class:`~.inputs.LiveInputs`), the
  checks of its typed fields, and the ``omni-toolbox tune`` command of the same design;
* :mod:`.engine`: the computations, each a call of the library functions the commands
  call (``design.tune.tune``, ``design.search.fastest``, ``simulate_batch``, the
  exports and processor in the loop), run in worker processes;
* :mod:`.service`: the shared cache and scheduler of those computations (the current
  design first, then its neighbours on the sliders, prefetched);
* :mod:`.page`: the Bokeh document of one browser tab;
* :mod:`.saving`: the save buttons, through the output rules of the commands;
* :mod:`.server`: the Bokeh server bound to 127.0.0.1.

Bokeh is the ``app`` extra (``python -m pip install -e ".[app]"``); :func:`require_bokeh`
says so in one line when it is missing.
"""

from __future__ import annotations

import importlib.util

from omni_toolbox.exceptions import OmniToolboxError

__all__ = ["INSTALL_HINT", "MissingDependencyError", "ServerError", "require_bokeh"]

INSTALL_HINT = 'python -m pip install "omni-toolbox[app]" (or -e ".[app]" in a checkout)'
"""What installs the page's web library (the command's one-line refusal)."""


class MissingDependencyError(OmniToolboxError, ImportError):
    """The web library of the live page (Bokeh) is not installed."""


class ServerError(OmniToolboxError, OSError):
    """The page cannot be served (its port is taken, say)."""


def require_bokeh() -> None:
    """Raise :class:`MissingDependencyError` naming the install command if Bokeh is missing."""
    if importlib.util.find_spec("bokeh") is None:
        raise MissingDependencyError(f"omni-toolbox app needs Bokeh: {INSTALL_HINT}")
