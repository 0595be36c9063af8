"""The live page in a real browser: Debian's Chromium, driven by selenium.

Starts ``omni-toolbox app`` on a free port, moves the speed slider with the keyboard,
waits for the verdict to change, checks the page's numbers against ``omni-toolbox tune
--json`` for the command the page shows (a process: the oracle), types a bad box entry
(an inline message, the design kept), saves the gains and compares the file with
``tune --out``, and writes a screenshot under ``tmp_path``.
"""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("bokeh", reason="the live page needs Bokeh (the app extra)")
pytest.importorskip("selenium", reason="the browser test needs selenium (the test extra)")

from omni_toolbox.app.live.browser import DEBIAN_PACKAGES, PageDriver, RunningApp, browser_paths

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        browser_paths() is None,
        reason=f"needs Debian's {' and '.join(DEBIAN_PACKAGES)} (apt-get install "
        f"{' '.join(DEBIAN_PACKAGES)})",
    ),
]


def _command(page: PageDriver) -> str:
    text = page.text("command")
    return re.sub(r"</?code>", "", text)


def _tune(arguments: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "omni_toolbox", "tune", *arguments],
        capture_output=True,
        text=True,
        check=False,
        cwd=cwd,
    )


def test_move_the_slider_check_against_tune_and_save(tmp_path: Path) -> None:
    from selenium.webdriver.common.keys import Keys

    work = tmp_path / "work"
    work.mkdir()
    with RunningApp(cwd=work) as app:
        page = PageDriver(app.url)
        try:
            first = page.wait_for(lambda: _command(page), timeout=90)
            assert first.startswith("omni-toolbox tune --omega-n 4.716 --zeta 1 ")
            page.wait_for(lambda: page.text("verdict").startswith("<b>Certified"), timeout=60)
            before = page.text("verdict")

            page.press("omni-speed", Keys.ARROW_LEFT)  # one grid level slower: 4.287 rad/s
            command = page.wait_for(
                lambda: _command(page) if _command(page) != first else None, timeout=60
            )
            assert command.startswith("omni-toolbox tune --omega-n 4.287 --zeta 1 ")
            page.wait_for(lambda: page.text("verdict") != before, timeout=30)
            verdict = page.text("verdict")
            volts = [float(v) for v in page.data("wheels", "volts")]
            poles = sorted(float(v) for v in page.data("poles_s", "re"))

            arguments = command.split()[2:]
            oracle = _tune([*arguments, "--json"], tmp_path)
            assert oracle.returncode == 0, oracle.stderr
            data = json.loads(oracle.stdout)
            assert data["certified"] is True and verdict.startswith("<b>Certified")
            assert len(volts) == len(data["voltage_needed"])
            for shown, expected in zip(volts, data["voltage_needed"], strict=True):
                assert math.isclose(shown, expected, rel_tol=1e-12)
            expected_poles = sorted(p[0] for axis in data["poles_continuous"] for p in axis)
            assert poles == pytest.approx(expected_poles, rel=1e-12)
            worst = max(data["voltage_needed"])
            assert f"no wheel needs more than {worst:.4g} V of 24 V" in verdict
            bound = data["steady_error_bound"]
            assert f"{bound[0] * 1e3:.3g} mm, {bound[1] * 1e3:.3g} mm" in verdict

            # A negative mass: an inline message naming it, the design kept.
            page.type_into("omni-box_mass", "-0.1")
            message = page.wait_for(lambda: page.text("field_message"), timeout=20)
            assert message.startswith("mass (relative, +-): -0.1 is outside [0, 1)")
            assert page.text("verdict") == verdict and _command(page) == command
            page.type_into("omni-box_mass", "0.2")
            page.wait_for(lambda: page.text("field_message") == "", timeout=20)

            # Save the gains; the file is tune --out's for the same command.
            saved = tmp_path / "saved"
            page.type_into("omni-save_folder", str(saved))
            page.wait_for(lambda: page.value("save_folder") == str(saved), timeout=20)
            page.click("omni-save_gains")
            line = page.wait_for(lambda: page.text("save_text"), timeout=30)
            assert line == f"wrote {saved / 'gains.toml'}"
            out = tmp_path / "tune.toml"
            written = _tune([*arguments, "--out", str(out)], tmp_path)
            assert written.returncode == 0, written.stderr
            assert (saved / "gains.toml").read_bytes() == out.read_bytes()
            manifest = json.loads((saved / "omni-toolbox-manifest.json").read_text())
            assert "gains.toml" in json.dumps(manifest)

            # Saving again over its own unchanged file is fine; over a file of yours it is not.
            (saved / "gains.toml").write_text("# mine\n")
            page.click("omni-save_gains")
            refused = page.wait_for(
                lambda: page.text("save_text") if "error" in page.text("save_text") else None,
                timeout=30,
            )
            assert "gains.toml" in refused
            assert (saved / "gains.toml").read_text() == "# mine\n"

            page.screenshot(tmp_path / "page.png")
            assert (tmp_path / "page.png").stat().st_size > 10_000
        finally:
            page.close()
        status, stderr, seconds = app.stop(signal.SIGTERM)
    assert status == 143 and seconds < 2.0
    assert stderr == "error: interrupted by SIGTERM; nothing more was written\n"
    assert list(work.iterdir()) == []
