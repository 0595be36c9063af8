"""Driving the live page in a real browser: the helpers of its browser test and benchmark.

:class:`RunningApp` starts ``omni-toolbox app --no-browser`` as a process and stops it
with a signal; :class:`PageDriver` opens the page in Debian's headless Chromium through
``chromium-driver`` and selenium, moves sliders with the keyboard, types into fields,
clicks buttons and reads the page's models (their ``name`` on the Bokeh side, and the
CSS class ``omni-<name>`` of the widgets, :mod:`.page`). Nothing here is used by the
command itself.
"""

from __future__ import annotations

import os
import queue
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["DEBIAN_PACKAGES", "PageDriver", "RunningApp", "browser_paths"]

DEBIAN_PACKAGES = ("chromium", "chromium-driver")
"""The Debian packages of the browser and its driver."""


def browser_paths() -> tuple[str, str] | None:
    """``(chromium, chromedriver)`` if both are installed, else None."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if chromium is None or driver is None:
        return None
    return chromium, driver


class RunningApp:
    """``omni-toolbox app --no-browser ARGS`` in a process, its address read from its stdout."""

    def __init__(
        self,
        arguments: Sequence[str] = (),
        *,
        cwd: Path,
        start_timeout: float = 60.0,
        environment: dict[str, str] | None = None,
    ) -> None:
        command = [sys.executable, "-m", "omni_toolbox", "app", "--no-browser", *arguments]
        env = {**os.environ, **(environment or {})}
        self.process = subprocess.Popen(
            command,
            cwd=cwd,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            stdin=subprocess.DEVNULL,
            text=True,
            env=env,
        )
        self._lines: queue.Queue[str] = queue.Queue()
        self._errors: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()
        self._error_reader = threading.Thread(target=self._read_errors, daemon=True)
        self._error_reader.start()
        try:
            line = self._lines.get(timeout=start_timeout)
        except queue.Empty:
            self.stop()
            raise RuntimeError("omni-toolbox app printed no address in time") from None
        self.first_line = line.strip()
        words = [w for w in self.first_line.split() if w.startswith("http://")]
        if not words:
            self.stop()
            raise RuntimeError(f"omni-toolbox app printed {self.first_line!r}, no address")
        self.url = words[0]
        self.port = int(self.url.rstrip("/").rsplit(":", 1)[1])

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self._lines.put(line)

    def _read_errors(self) -> None:
        assert self.process.stderr is not None
        for line in self.process.stderr:
            self._errors.append(line)

    def stop(self, number: int = signal.SIGTERM, timeout: float = 10.0) -> tuple[int, str, float]:
        """Send ``number``; return the exit status, the stderr text and the seconds it took."""
        start = time.perf_counter()
        if self.process.poll() is None:
            self.process.send_signal(number)
        try:
            self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        seconds = time.perf_counter() - start
        # A process left behind holding stderr would keep it open: wait a little only.
        self._error_reader.join(timeout=3.0)
        return self.process.returncode, "".join(self._errors), seconds

    def __enter__(self) -> RunningApp:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.process.poll() is None:
            self.stop(signal.SIGKILL)


_FIND = """
const want = arguments[0], inner = arguments[1];
function walk(root) {
  for (const el of root.querySelectorAll('*')) {
    if (el.classList && el.classList.contains(want)) {
      if (!inner) return el;
      return (el.shadowRoot || el).querySelector(inner);
    }
    if (el.shadowRoot) { const found = walk(el.shadowRoot); if (found) return found; }
  }
  return null;
}
return walk(document);
"""
"""Find the element of CSS class ``arguments[0]`` through the shadow roots Bokeh renders into,
and in it ``arguments[1]`` (a selector), if given."""

_WATCH = """
const model = Bokeh.documents[0].get_model_by_name(arguments[0]);
window.__omni_changes = window.__omni_changes || {};
window.__omni_changes[arguments[0]] = [];
model.properties.text.change.connect(
    () => window.__omni_changes[arguments[0]].push([performance.now(), model.text]));
return true;
"""
"""Record the browser's time of every change of a Div's text (its model's ``text``)."""


class PageDriver:
    """The page in headless Chromium through selenium (module docstring)."""

    def __init__(self, url: str, *, size: tuple[int, int] = (1400, 1250)) -> None:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service

        paths = browser_paths()
        if paths is None:
            raise RuntimeError(f"needs Debian's {' and '.join(DEBIAN_PACKAGES)}")
        options = webdriver.ChromeOptions()
        for argument in (
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            f"--window-size={size[0]},{size[1]}",
        ):
            options.add_argument(argument)
        options.binary_location = paths[0]
        self.driver = webdriver.Chrome(service=Service(paths[1]), options=options)
        self.driver.get(url)
        self.wait_for(lambda: self.script("return !!(window.Bokeh && Bokeh.documents.length)"))

    def close(self) -> None:
        """Quit the browser."""
        self.driver.quit()

    def script(self, code: str, *arguments: Any) -> Any:
        """Run ``code`` in the page."""
        return self.driver.execute_script(code, *arguments)

    def text(self, name: str) -> str:
        """The text of the Div named ``name`` (as the server last set it)."""
        return str(
            self.script("return Bokeh.documents[0].get_model_by_name(arguments[0]).text", name)
        )

    def data(self, name: str, column: str) -> list[Any]:
        """Column ``column`` of the ColumnDataSource named ``name``."""
        return list(
            self.script(
                "const s = Bokeh.documents[0].get_model_by_name(arguments[0]);"
                "return Array.from(s.data[arguments[1]]);",
                name,
                column,
            )
        )

    def value(self, name: str) -> Any:
        """The ``value`` of the widget named ``name``."""
        return self.script("return Bokeh.documents[0].get_model_by_name(arguments[0]).value", name)

    def wait_for(
        self, predicate: Callable[[], Any], *, timeout: float = 60.0, every: float = 0.02
    ) -> Any:
        """Poll ``predicate`` until it is truthy; its value, or TimeoutError."""
        end = time.monotonic() + timeout
        while True:
            value = predicate()
            if value:
                return value
            if time.monotonic() > end:
                raise TimeoutError("the page did not reach the expected state in time")
            time.sleep(every)

    def element(self, css_class: str, inner: str | None = None) -> Any:
        """The element of class ``css_class`` (and ``inner`` in it) through the shadow roots."""
        found = self.wait_for(lambda: self.script(_FIND, css_class, inner), timeout=20.0)
        return found

    def press(self, css_class: str, key: str) -> None:
        """Press ``key`` (a selenium ``Keys`` value) on the handle of the slider ``css_class``."""
        self.element(css_class, ".noUi-handle").send_keys(key)

    def type_into(self, css_class: str, text: str) -> None:
        """Replace the text of the input ``css_class`` and press Enter."""
        from selenium.webdriver.common.keys import Keys

        field = self.element(css_class, "input")
        self.script("arguments[0].value = '';", field)  # typed over, as a person selects all
        field.send_keys(text, Keys.ENTER)

    def click(self, css_class: str) -> None:
        """Click the button ``css_class``."""
        self.element(css_class, "button").click()

    def watch(self, name: str) -> None:
        """Start recording the changes of Div ``name`` (:meth:`changes`)."""
        self.script(_WATCH, name)

    def now(self) -> float:
        """The page's clock, ms (``performance.now()``)."""
        return float(self.script("return performance.now()"))

    def changes(self, name: str) -> list[tuple[float, str]]:
        """``(time in ms, text)`` of every change of Div ``name`` since :meth:`watch`."""
        rows = self.script("return window.__omni_changes[arguments[0]]", name) or []
        return [(float(t), str(text)) for t, text in rows]

    def screenshot(self, path: Path) -> None:
        """A PNG of the page."""
        self.driver.save_screenshot(str(path))
