"""The Bokeh server of the live page, bound to 127.0.0.1 only.

:func:`serve` binds a port (a free one by default), prints the address, opens the
browser unless told not to and runs until interrupted; the caller
(``omni_toolbox.app.cli``) turns Ctrl-C and SIGTERM into its one line and status 130
or 143. The worker processes are stopped on the way out, whatever ends the loop.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import threading
import webbrowser
from collections.abc import Callable
from typing import Any

from omni_toolbox.app.live.inputs import LiveInputs

__all__ = ["ADDRESS", "free_port", "serve"]

ADDRESS = "127.0.0.1"
"""The only address the page is served on."""


LOG_VARIABLE = "OMNI_TOOLBOX_APP_LOG"
"""An environment variable naming a file: Bokeh's and Tornado's log (errors included) goes
there, for debugging the page; never to the terminal."""


def _quiet() -> None:
    """No Bokeh or Tornado log lines (and no tracebacks) on the terminal (:data:`LOG_VARIABLE`)."""
    target = os.environ.get(LOG_VARIABLE)
    handler: logging.Handler = logging.FileHandler(target) if target else logging.NullHandler()
    for name in ("bokeh", "tornado", "tornado.access", "tornado.application", "tornado.general"):
        logger = logging.getLogger(name)
        logger.handlers.clear()
        logger.addHandler(handler)
        logger.propagate = False
        logger.setLevel(logging.INFO if target else logging.CRITICAL)


def free_port() -> int:
    """A port of 127.0.0.1 free now (the system's choice)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((ADDRESS, 0))
        return int(probe.getsockname()[1])


def _server(factory: Any, port_given: bool, *arguments: Any, **options: Any) -> Any:
    """``factory(*arguments, **options)``, a port that cannot be bound as one line."""
    from omni_toolbox.app.live import ServerError

    try:
        return factory(*arguments, **options)
    except OSError as error:
        reason = error.strerror or str(error)
        where = f"--port {options['port']}" if port_given else f"port {options['port']}"
        raise ServerError(
            f"{where}: cannot listen on {ADDRESS} ({reason}); choose another port, or leave "
            "--port out for a free one"
        ) from None


def serve(
    initial: LiveInputs,
    *,
    port: int = 0,
    browser: bool = True,
    gains_file: str | None = None,
    announce: Callable[[str], None] = print,
    workers: int | None = None,
) -> None:
    """Serve the page on ``127.0.0.1:port`` until interrupted (module docstring)."""
    from bokeh.application import Application
    from bokeh.application.handlers.function import FunctionHandler
    from bokeh.server.server import Server

    from omni_toolbox.app.live.page import LivePage
    from omni_toolbox.app.live.service import Service

    _quiet()
    port_given = bool(port)
    if not port:
        port = free_port()
    service = Service(workers)
    server: Any = None
    try:

        def make_document(document: Any) -> None:
            LivePage(document, service, initial, gains_file=gains_file)

        application = Application(FunctionHandler(make_document))
        server = _server(
            Server,
            port_given,
            {"/": application},
            address=ADDRESS,
            port=port,
            allow_websocket_origin=[f"{ADDRESS}:{port}", f"localhost:{port}"],
            num_procs=1,
        )
        server.start()
        url = f"http://{ADDRESS}:{port}/"
        announce(f"live design page on {url} (Ctrl-C stops it)")
        if browser:
            threading.Thread(target=webbrowser.open, args=(url,), daemon=True).start()
        server.io_loop.start()
    finally:
        service.close()
        if server is not None:
            with contextlib.suppress(Exception):  # already stopping
                server.stop()
