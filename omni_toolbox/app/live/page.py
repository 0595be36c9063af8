"""The Bokeh document of one browser tab: the controls, the verdict and the live views.

What the page shows is what ``omni-toolbox tune`` certifies for the same options: the
design is ``design.tune.tune``'s and the figures are those of ``tune --json``
(:func:`.engine.compute_design`). A change of a control looks the design up in the
shared :class:`~.service.Service`: a computed one is shown in the same round trip, an
uncomputed one is queued first and shown when it arrives (the verdict says "computing"
meanwhile and the last design stays on screen). After each change the designs of the
neighbouring slider positions are prefetched. The simulations, the fix command and
the firmware figures follow when ready; each view says when it is stale.

A bad value in a typed field is an inline message under the fields; the last valid
design stays shown.

The widgets are built by :class:`.layout.PageLayout`; the texts and tables by :mod:`.views`.
"""

from __future__ import annotations

import contextlib
import html
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from bokeh.document import Document

from omni_toolbox.app.live import engine, saving
from omni_toolbox.app.live.inputs import (
    FORMS,
    LEVELS,
    SCENARIO_CHOICES,
    FieldError,
    LiveInputs,
    parse_box,
    parse_voltage,
)
from omni_toolbox.app.live.layout import OVERSHOOT as _OVERSHOOT
from omni_toolbox.app.live.layout import RATE as _RATE
from omni_toolbox.app.live.layout import ZETA as _ZETA
from omni_toolbox.app.live.layout import PageLayout
from omni_toolbox.app.live.service import Failed, Service, Task
from omni_toolbox.app.live.views import COLOURS as _COLOURS
from omni_toolbox.app.live.views import loops_table as _loops_table
from omni_toolbox.app.live.views import options_list as _options
from omni_toolbox.app.live.views import pole_columns as _poles
from omni_toolbox.app.live.views import verdict_sentence
from omni_toolbox.exceptions import OmniToolboxError

__all__ = ["LivePage", "verdict_sentence"]


class LivePage(PageLayout):
    """The controls and views of one tab (module docstring)."""

    def __init__(
        self,
        document: Document,
        service: Service,
        initial: LiveInputs,
        *,
        gains_file: str | None = None,
        save_folder: str = "omni_app",
    ) -> None:
        self.document = document
        self.service = service
        self.current = initial
        self.gains_file = gains_file
        self.shown: engine.DesignResult | None = None
        self.shown_inputs: LiveInputs | None = None
        self.fix: engine.FixResult | None = None
        self.saves = 0
        self._build(initial, save_folder)
        self._show_design()
        document.add_periodic_callback(self._status, 500)

    # -- widgets ---------------------------------------------------------------------------

    def _read(self) -> LiveInputs:
        """The controls as :class:`LiveInputs`; :class:`FieldError` for a bad typed field."""
        form = FORMS[int(self.form.active or 0)]
        shape = float(self.zeta.value if form == "poles" else self.overshoot.value)
        box = parse_box({name: field.value for name, field in self.box.items()})
        voltage = parse_voltage(self.voltage.value)
        base = self.current
        try:
            robot = base.robot.__class__(**{**base.robot.to_dict(), "voltage_limit": voltage})
        except (OmniToolboxError, ValueError) as error:
            raise FieldError("voltage_limit", f"voltage limit: {error}") from None
        return base.replace(
            robot=robot,
            uncertainty=box,
            form=form,
            level=int(self.speed.value),
            shape=round(shape, 6),
            sample_rate=float(self.rate.value),
            scenarios=SCENARIO_CHOICES[self.scenario.value],
            start=self.start.value,
        )

    def _form_changed(self, attr: str, old: Any, new: Any) -> None:
        self.zeta.visible = new == 0
        self.overshoot.visible = new == 1
        self._changed(attr, old, new)

    def _changed(self, attr: str, old: Any, new: Any) -> None:
        self._changed_at = time.perf_counter()
        try:
            inputs = self._read()
        except FieldError as error:
            self.message.text = html.escape(f"{error} (the design shown is the last valid one)")
            return
        self.message.text = ""
        if inputs == self.current and self.shown is not None:
            return
        self.current = inputs
        self.speed.title = self._speed_title(inputs)
        self._show_design()

    # -- the design ------------------------------------------------------------------------

    def _later(self, method: Callable[..., None], *arguments: Any) -> Callable[[Any], None]:
        """A worker callback that runs ``method(*arguments, result)`` on this document."""
        document = self.document

        def callback(result: Any) -> None:
            with contextlib.suppress(Exception):  # the tab was closed
                document.add_next_tick_callback(partial(method, *arguments, result))

        return callback

    def _show_design(self) -> None:
        inputs = self.current
        task = Task(("design", inputs), engine.compute_design, (inputs,))
        result = self.service.request(
            task, priority=0, callback=self._later(self._design_arrived, inputs)
        )
        if result is not None:
            self._render(inputs, result)
        else:
            self.status.text = "computing the design ..."
        self.service.prefetch(self._neighbours(inputs))

    def _design_arrived(self, inputs: LiveInputs, result: Any) -> None:
        if inputs == self.current:
            self._render(inputs, result)

    def _neighbours(self, inputs: LiveInputs) -> list[Task]:
        """The designs one move away, nearest first: every speed level, shape and rate steps."""
        near: list[LiveInputs] = []
        low, high = LEVELS
        shape_step = _ZETA[2] if inputs.form == "poles" else _OVERSHOOT[2]
        shape_range = _ZETA if inputs.form == "poles" else _OVERSHOOT
        for distance in range(1, high - low + 1):
            for level in (inputs.level + distance, inputs.level - distance):
                if low <= level <= high:
                    near.append(inputs.replace(level=level))
            if distance == 1:
                for shape in (inputs.shape + shape_step, inputs.shape - shape_step):
                    if shape_range[0] - 1e-9 <= shape <= shape_range[1] + 1e-9:
                        near.append(inputs.replace(shape=round(shape, 6)))
                for rate in (inputs.sample_rate + _RATE[2], inputs.sample_rate - _RATE[2]):
                    if _RATE[0] <= rate <= _RATE[1]:
                        near.append(inputs.replace(sample_rate=rate))
        return [Task(("design", n), engine.compute_design, (n,)) for n in near]

    def _render(self, inputs: LiveInputs, result: Any) -> None:
        self.shown_inputs = inputs
        self.command.text = f"<code>{html.escape(inputs.command())}</code>"
        self.status.text = ""
        if isinstance(result, Failed) or result.design is None:
            reason = result.reason if isinstance(result, Failed) else result.error
            self.shown = None
            self.verdict.text = (
                f"<b>Refused: {html.escape(str(reason))}</b> (tune exits 2 with this line)"
            )
            self.detail.text = ""
            self.wheels.data = {"wheel": [], "volts": [], "colour": []}
            self.poles_s.data = {"re": [], "im": [], "axis": [], "colour": []}
            self.poles_z.data = {"re": [], "im": [], "axis": [], "colour": []}
            self.loops.text = ""
            self.runs_title.text = ""
            self.firmware.text = ""
            return
        self.shown = result
        design, data = result.design, result.data
        certificate = design.certificate
        self.fix = None
        if not certificate.certified:
            task = Task(("fix", inputs), engine.compute_fix, (inputs,), lane="slow")
            found = self.service.request(
                task, priority=2, callback=self._later(self._fix_arrived, inputs)
            )
            if found is not None and not isinstance(found, Failed):
                self.fix = found
        self._show_verdict()
        self.detail.text = html.escape(certificate.reason)
        needed = list(certificate.voltage_needed)
        limit = certificate.voltage_limit
        factors = [str(i + 1) for i in range(len(needed))]
        if list(self.volts_plot.x_range.factors) != factors:  # a re-layout in the browser
            self.volts_plot.x_range.factors = factors
        self.wheels.data = {
            "wheel": [str(i + 1) for i in range(len(needed))],
            "volts": needed,
            "colour": ["#d62728" if v > limit else "#2ca02c" for v in needed],
        }
        if self.limit.location != limit:
            self.limit.location = limit
            self.run_limit.location = limit
        self.poles_s.data = _poles(data["poles_continuous"])
        self.poles_z.data = _poles(data["poles_discrete"])
        self.loops.text = _loops_table(data)
        self.timing.text = f"{(time.perf_counter() - self._changed_at) * 1e3:.1f}"
        if list(self.run_scenario.options) != list(inputs.scenarios):
            self.run_scenario.options = _options(inputs.scenarios)
        if self.run_scenario.value not in inputs.scenarios:
            self.run_scenario.value = inputs.scenarios[0]
        self._request_runs()
        self._request_firmware()

    def _show_verdict(self) -> None:
        if self.shown is None or self.shown_inputs is None:
            return
        sentence = verdict_sentence(
            self.shown_inputs, self.shown.design, self.shown.data or {}, self.fix
        )
        self.verdict.text = f"<b>{html.escape(sentence)}</b>"

    def _fix_arrived(self, inputs: LiveInputs, result: Any) -> None:
        if inputs != self.shown_inputs:
            return
        if isinstance(result, Failed):
            result = engine.FixResult(None, result.reason)
        self.fix = result
        self._show_verdict()

    # -- the heavier views -----------------------------------------------------------------

    def _request_runs(self) -> None:
        inputs = self.shown_inputs
        if self.shown is None or inputs is None:
            return
        scenario = self.run_scenario.value
        task = Task(
            ("runs", inputs, scenario), engine.compute_runs, (self.shown.design, inputs, scenario)
        )
        self.runs_title.text = f"<b>ISMC on {scenario}</b> (simulating ...; the plots are stale)"
        result = self.service.request(
            task, priority=1, callback=self._later(self._runs_arrived, inputs, scenario)
        )
        if result is not None:
            self._runs_arrived(inputs, scenario, result)

    def _runs_arrived(self, inputs: LiveInputs, scenario: str, result: Any) -> None:
        if inputs != self.shown_inputs or scenario != self.run_scenario.value:
            return
        if isinstance(result, Failed) or result.error:
            reason = result.reason if isinstance(result, Failed) else result.error
            self.runs_title.text = (
                f"<b>ISMC on {scenario}</b>: not simulated ({html.escape(reason)})"
            )
            return
        # float32 arrays: sent as binary buffers, not as JSON numbers.
        xs = [result.t.astype(np.float32)] * len(result.labels)
        self.runs.data = {
            "xs": xs,
            "e": list(result.position_error_mm.astype(np.float32)),
            "u": list(result.voltage.astype(np.float32)),
            "r": list(result.surface_ratio.astype(np.float32)),
            "label": list(result.labels),
            "colour": list(_COLOURS[: len(result.labels)]),
        }
        peak = float(np.max(result.surface_ratio[:, result.t > 0.0])) if result.t.size > 1 else 0.0
        self.runs_title.text = (
            f"<b>ISMC on {scenario}</b>, ideal sensing: the nominal plant and three corners of "
            "the box with its largest loads (compiled simulator, RK4); "
            f"largest |s|/Phi after the start {peak:.3g}, largest |u| "
            f"{float(np.max(result.voltage)):.4g} V of {result.voltage_limit:g} V"
        )

    def _request_firmware(self) -> None:
        inputs = self.shown_inputs
        if self.shown is None or self.shown.design is None or inputs is None:
            return
        task = Task(
            ("firmware", inputs),
            engine.compute_firmware,
            (inputs.robot, self.shown.design.gains),
            lane="slow",
        )
        result = self.service.request(
            task, priority=3, callback=self._later(self._firmware_arrived, inputs)
        )
        if result is not None:
            self._firmware_arrived(inputs, result)
        elif "stale" not in self.firmware.text:
            self.firmware.text = (
                "<b>Firmware</b> (stale: building and running the current design under QEMU ...) "
                + self.firmware.text.removeprefix("<b>Firmware</b> ")
            )

    def _firmware_arrived(self, inputs: LiveInputs, result: Any) -> None:
        if inputs != self.shown_inputs:
            return
        if isinstance(result, Failed) or result.error:
            reason = result.reason if isinstance(result, Failed) else result.error
            self.firmware.text = f"<b>Firmware</b>: not measured ({html.escape(str(reason))})"
            return
        rows = "".join(
            f"<tr><td>{target}</td><td>{kind}</td><td>{count:.1f}</td><td>{flash}</td></tr>"
            for target, kind, count, flash in result.rows
        )
        self.firmware.text = (
            "<b>Firmware</b> of the current design (ISMC step, arm-none-eabi-gcc -O2, under "
            "QEMU):<table><tr><th>target</th><th>arithmetic</th><th>instructions per step"
            f"</th><th>controller flash (bytes)</th></tr>{rows}</table>"
        )

    # -- buttons ---------------------------------------------------------------------------

    def _fastest(self) -> None:
        inputs = self.current
        self.fastest_text.text = "searching the bandwidth (tune --fastest) ..."
        task = Task(
            ("fastest", inputs.replace(level=0)), engine.compute_fastest, (inputs,), lane="slow"
        )
        result = self.service.request(
            task, priority=1, callback=self._later(self._fastest_arrived, inputs)
        )
        if result is not None:
            self._fastest_arrived(inputs, result)

    def _fastest_arrived(self, inputs: LiveInputs, result: Any) -> None:
        if isinstance(result, Failed) or result.level is None:
            reason = result.reason if isinstance(result, Failed) else result.error
            self.fastest_text.text = html.escape(f"tune --fastest: {reason}")
            return
        lines = "<br>".join(html.escape(line) for line in result.lines)
        found = inputs.replace(level=result.level)
        self.fastest_text.text = (
            f"fastest certified on this grid: {html.escape(' '.join(found.spec_arguments()))}"
            f"<br><small>{lines}</small>"
        )
        if inputs == self.current:
            self.speed.value = result.level
            self._changed("value", None, result.level)

    def _save(self, kind: str) -> None:
        folder_text = self.folder.value.strip()
        inputs, shown = self.shown_inputs, self.shown
        if not folder_text:
            self.save_text.text = "save folder: empty; expected a folder name"
            return
        if shown is None or inputs is None or inputs != self.current:
            self.save_text.text = "no design to save yet (the current one is being computed)"
            return
        folder = Path(folder_text).expanduser()
        if kind == "gains":
            try:
                line = saving.save_gains(folder, inputs, shown.design, self.gains_file)
            except (OmniToolboxError, OSError) as error:
                line = f"error: {error}"
            self.save_text.text = html.escape(line)
            return
        self.saves += 1
        self.save_text.text = f"saving the {kind} ..."
        task = Task(
            ("save", kind, self.saves, id(self)),
            engine.run_save,
            (kind, folder, inputs, shown.design, self.gains_file),
            lane="slow",
        )
        self.service.request(task, priority=0, callback=self._later(self._saved))

    def _saved(self, result: Any) -> None:
        text = result.reason if isinstance(result, Failed) else str(result)
        self.save_text.text = html.escape(text)

    def _status(self) -> None:
        pending = self.service.pending()
        text = (
            f"background: {pending} computations queued or running (neighbouring designs, "
            "simulations, firmware)"
            if pending
            else "background: idle"
        )
        if self.status.text != text:
            self.status.text = text
