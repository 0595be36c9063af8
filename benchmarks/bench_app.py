"""``omni-toolbox app``: slider change to updated verdict, measured in a real browser.

Starts the page (``omni-toolbox app --no-browser``) and drives it in Debian's headless
Chromium with selenium (``omni_toolbox.app.live.browser``). The latency of one move is
the browser's time from just before the key press on the speed slider (one grid level,
10 %) to the change of the shown design's command line, which the server sets in the
same update as the verdict, the wheel voltages, poles and margins.

* **prefetched**: after the page has prefetched (its background status idle), 20 moves
  over the speed grid, one every 1.5 s (a person looking at each); target p95 <= 200 ms (issue 27);
* **not prefetched**: 3 new values typed into the box's mass field (no box value is
  prefetched): a design computed on demand, to the change of the verdict; no target.

Without Bokeh, selenium or Chromium the benchmark says so in its note and reports nothing.
"""

from __future__ import annotations

import os
import signal
import statistics
import tempfile
import time
from pathlib import Path

from benchmarks.harness import Row

_MOVES = 20
_TARGET_MS = 200.0


def _p95(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(0.95 * (len(ordered) - 1)))]


def _timed(page: object, name: str, act: object) -> float:
    """``act()``; the browser's ms from just before it until Div ``name`` changed."""
    from omni_toolbox.app.live.browser import PageDriver

    assert isinstance(page, PageDriver) and callable(act)
    page.watch(name)
    before = page.text(name)
    start = page.now()
    act()
    changes = page.wait_for(
        lambda: [c for c in page.changes(name) if c[1] != before], timeout=120.0, every=0.01
    )
    return changes[0][0] - start


def run() -> list[Row]:
    """The two latencies (module docstring)."""
    try:
        import bokeh  # noqa: F401
        import selenium  # noqa: F401
    except ImportError:
        note = "needs bokeh and selenium"
        return [Row("app: verdict after a slider move", float("nan"), "ms", note)]
    from selenium.webdriver.common.keys import Keys

    from omni_toolbox.app.live.browser import (
        DEBIAN_PACKAGES,
        PageDriver,
        RunningApp,
        browser_paths,
    )

    if browser_paths() is None:
        note = f"needs Debian's {' and '.join(DEBIAN_PACKAGES)}"
        return [Row("app: verdict after a slider move", float("nan"), "ms", note)]
    with tempfile.TemporaryDirectory() as scratch, RunningApp(cwd=Path(scratch)) as app:
        page = PageDriver(app.url)
        try:
            page.wait_for(lambda: page.text("command"), timeout=120.0)
            started = time.perf_counter()
            page.wait_for(lambda: page.text("status") == "background: idle", timeout=300.0)
            warm_up = time.perf_counter() - started
            warm: list[float] = []
            keys = [Keys.ARROW_RIGHT] * (_MOVES // 2) + [Keys.ARROW_LEFT] * (_MOVES // 2)
            handle = page.element("omni-speed", ".noUi-handle")  # found before the clock starts
            server: list[float] = []
            for key in keys:
                warm.append(_timed(page, "command", lambda key=key: handle.send_keys(key)))
                server.append(float(page.text("timing")))
                time.sleep(1.5)  # the simulations of the last move land meanwhile
            cold: list[float] = []
            field = page.element("omni-box_mass", "input")
            for mass in ("0.21", "0.22", "0.23"):
                page.script("arguments[0].value = '';", field)
                cold.append(
                    _timed(page, "verdict", lambda mass=mass: field.send_keys(mass, Keys.ENTER))
                )
        finally:
            page.close()
        app.stop(signal.SIGTERM)
    p95 = _p95(warm)
    load = os.getloadavg()[0]
    return [
        Row(
            "app: verdict after a speed-slider move, p95",
            p95,
            "ms",
            f"target <= {_TARGET_MS:g} ms ({'met' if p95 <= _TARGET_MS else 'MISSED'}); "
            f"{_MOVES} moves, median {statistics.median(warm):.0f} ms, prefetched "
            f"({warm_up:.0f} s after the first design); load average {load:.1f} on "
            f"{os.cpu_count()} cores",
        ),
        Row(
            "app: of which the server, median",
            statistics.median(server),
            "ms",
            f"change received to design shown (cache hit), p95 {_p95(server):.0f} ms; the rest is "
            "the browser and the websocket",
        ),
        Row(
            "app: verdict after a move not prefetched, median",
            statistics.median(cold),
            "ms",
            "a new box mass typed: the design computed on demand (3 values)",
        ),
    ]
