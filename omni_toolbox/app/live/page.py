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
"""

from __future__ import annotations

import contextlib
import html
import math
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from bokeh.document import Document
from bokeh.layouts import column, row
from bokeh.models import ColumnDataSource
from bokeh.models.annotations import Span
from bokeh.models.widgets import Button, Div, RadioButtonGroup, Select, Slider, TextInput
from bokeh.plotting import figure

from omni_toolbox.app.live import engine, saving
from omni_toolbox.app.live.inputs import (
    BOX_FIELDS,
    FORMS,
    LEVELS,
    SCENARIO_CHOICES,
    STARTS,
    FieldError,
    LiveInputs,
    parse_box,
    parse_voltage,
    speed_spec,
)
from omni_toolbox.app.live.service import Failed, Service, Task
from omni_toolbox.exceptions import OmniToolboxError

__all__ = ["LivePage", "verdict_sentence"]

_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
_AXES = ("x", "y", "theta")
_ZETA = (0.4, 2.0, 0.05)
_OVERSHOOT = (1.0, 30.0, 1.0)
_RATE = (200.0, 5000.0, 100.0)


def _join(names: tuple[str, ...]) -> str:
    return " and ".join(names)


def verdict_sentence(
    inputs: LiveInputs, design: Any, data: dict[str, Any], fix: engine.FixResult | None
) -> str:
    """The certificate in one sentence (plain text; the page shows it in bold)."""
    certificate = design.certificate
    needed = list(certificate.voltage_needed)
    worst = int(np.argmax(needed))
    limit = certificate.voltage_limit
    scenarios = _join(certificate.scenarios)
    if certificate.certified:
        bound = data.get("steady_error_bound") or [math.nan] * 3
        return (
            f"Certified: for every plant of the box with loads within its bounds, on {scenarios}, "
            f"|s_k| <= Phi at every sample, no wheel needs more than {needed[worst]:.4g} V "
            f"of {limit:g} V (wheel {worst + 1}) and |e| in the last second stays within "
            f"{bound[0] * 1e3:.3g} mm, {bound[1] * 1e3:.3g} mm, {bound[2] * 1e3:.3g} mrad."
        )
    if fix is None:
        remedy = "searching for a bandwidth that certifies ..."
    elif fix.inputs is None:
        remedy = fix.message
    else:
        remedy = f"{fix.inputs.command()} certifies."
    if certificate.saturating_wheels:
        wheel = certificate.saturating_wheels[0]
        axes = [_AXES.index(a) for a in certificate.limiting_axes if a in _AXES]
        axis = (
            f"; axis {_AXES[axes[0]]} may ask {certificate.demand[axes[0]]:.4g}, the drives give "
            f"{certificate.authority[axes[0]]:.4g} (m/s^2 or rad/s^2) at rest"
            if axes
            else ""
        )
        return (
            f"Not certified: wheel {wheel} may need up to {needed[wheel - 1]:.4g} V of "
            f"{limit:g} V on {scenarios} (worst case over the box){axis}; {remedy}"
        )
    reason = certificate.reason.removeprefix("not certified: ")
    return f"Not certified: {reason}; {remedy}"


def _figure(title: str, x_label: str, y_label: str, **options: Any) -> Any:
    plot = figure(
        title=title,
        height=options.pop("height", 220),
        width=options.pop("width", 400),
        toolbar_location=None,
        x_axis_label=x_label,
        y_axis_label=y_label,
        **options,
    )
    return plot


class LivePage:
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

    def _build(self, initial: LiveInputs, save_folder: str) -> None:
        self.form = RadioButtonGroup(
            labels=["omega_n and zeta", "settling time and overshoot"],
            active=FORMS.index(initial.form),
            name="form",
        )
        self.speed = Slider(
            start=LEVELS[0],
            end=LEVELS[1],
            step=1,
            value=initial.level,
            show_value=False,
            title=self._speed_title(initial),
            name="speed",
            width=300,
        )
        zeta = initial.shape if initial.form == "poles" else 1.0
        overshoot = initial.shape if initial.form == "transient" else 5.0
        self.zeta = Slider(
            start=_ZETA[0], end=_ZETA[1], step=_ZETA[2], value=zeta, title="zeta", name="zeta"
        )
        self.overshoot = Slider(
            start=_OVERSHOOT[0],
            end=_OVERSHOOT[1],
            step=_OVERSHOOT[2],
            value=overshoot,
            title="overshoot (%)",
            name="overshoot",
        )
        self.zeta.visible = initial.form == "poles"
        self.overshoot.visible = initial.form == "transient"
        self.rate = Slider(
            start=_RATE[0],
            end=_RATE[1],
            step=_RATE[2],
            value=initial.sample_rate,
            title="sample rate (Hz)",
            name="sample_rate",
        )
        label = next(k for k, v in SCENARIO_CHOICES.items() if v == initial.scenarios)
        self.scenario = Select(
            title="design scenarios",
            value=label,
            options=_options(SCENARIO_CHOICES),
            name="scenario",
        )
        self.start = Select(
            title="start", value=initial.start, options=_options(STARTS), name="start"
        )
        box = initial.uncertainty.to_dict()
        self.box = {
            name: TextInput(title=text, value=f"{box[name]:g}", name=f"box_{name}", width=190)
            for name, text in BOX_FIELDS.items()
        }
        self.voltage = TextInput(
            title="voltage limit (V)",
            value=f"{initial.robot.voltage_limit:g}",
            name="voltage_limit",
            width=190,
        )
        self.message = Div(text="", name="field_message", styles={"color": "#b00020"})
        self.fastest = Button(label="fastest certified", name="fastest", button_type="primary")
        self.fastest_text = Div(text="", name="fastest_text", width=400)
        for slider in (self.speed, self.zeta, self.overshoot, self.rate):
            slider.on_change("value_throttled", self._changed)
        self.form.on_change("active", self._form_changed)
        self.scenario.on_change("value", self._changed)
        self.start.on_change("value", self._changed)
        for field in (*self.box.values(), self.voltage):
            field.on_change("value", self._changed)
        self.fastest.on_click(self._fastest)

        self.verdict = Div(
            text="computing ...", name="verdict", width=900, styles={"font-size": "15px"}
        )
        self.command = Div(text="", name="command", width=900)
        self.detail = Div(text="", name="detail", width=900, styles={"color": "#555"})
        self.status = Div(text="", name="status", width=900, styles={"color": "#777"})
        # The server's own time from a control's change to the design shown, ms (benchmark).
        self.timing = Div(text="", name="timing", visible=False)
        self._changed_at = time.perf_counter()

        self.wheels = ColumnDataSource({"wheel": [], "volts": [], "colour": []}, name="wheels")
        volts = _figure(
            "worst-case |u| per wheel over the box (V)",
            "wheel",
            "V",
            x_range=["1", "2", "3"],
            width=300,
        )
        volts.vbar(x="wheel", top="volts", width=0.6, source=self.wheels, color="colour")
        self.limit = Span(
            location=initial.robot.voltage_limit, dimension="width", line_dash="dashed"
        )
        volts.add_layout(self.limit)
        self.volts_plot = volts

        self.poles_s = ColumnDataSource(
            {"re": [], "im": [], "axis": [], "colour": []}, name="poles_s"
        )
        self.poles_z = ColumnDataSource(
            {"re": [], "im": [], "axis": [], "colour": []}, name="poles_z"
        )
        splane = _figure("poles, continuous (s-plane)", "Re (1/s)", "Im (1/s)", width=300)
        splane.scatter("re", "im", source=self.poles_s, size=9, color="colour", marker="x")
        zplane = _figure(
            "poles, sampled with one delay (z-plane)", "Re", "Im", width=300, match_aspect=True
        )
        angle = np.linspace(0.0, 2.0 * math.pi, 200)
        zplane.line(np.cos(angle), np.sin(angle), color="#999")
        zplane.scatter("re", "im", source=self.poles_z, size=9, color="colour", marker="x")
        self.loops = Div(text="", name="loops", width=900)

        self.runs_title = Div(text="", name="runs_title", width=900)
        self.run_scenario = Select(
            title="simulated scenario",
            value=initial.scenarios[0],
            options=_options(initial.scenarios),
        )
        self.run_scenario.on_change("value", lambda attr, old, new: self._request_runs())
        self.runs = ColumnDataSource(
            {"xs": [], "e": [], "u": [], "r": [], "label": [], "colour": []}
        )
        error_plot = _figure("position error |(e_x, e_y)| (mm)", "t (s)", "mm", width=270)
        volt_plot = _figure("largest wheel |u| (V)", "t (s)", "V", width=270)
        ratio_plot = _figure("largest |s| / Phi over the axes", "t (s)", "|s|/Phi", width=270)
        for plot, key in ((error_plot, "e"), (volt_plot, "u"), (ratio_plot, "r")):
            plot.multi_line("xs", key, source=self.runs, color="colour", legend_field="label")
            plot.legend.label_text_font_size = "8pt"
            plot.legend.location = "top_right"
        self.run_limit = Span(
            location=initial.robot.voltage_limit, dimension="width", line_dash="dashed"
        )
        volt_plot.add_layout(self.run_limit)
        ratio_plot.add_layout(Span(location=1.0, dimension="width", line_dash="dashed"))
        self.firmware = Div(text="", name="firmware", width=900)

        self.folder = TextInput(title="save folder", value=save_folder, name="save_folder")
        self.save_gains_button = Button(label="save gains TOML", name="save_gains")
        self.save_report_button = Button(label="save report (design)", name="save_report")
        self.save_export_button = Button(label="save C export", name="save_export")
        self.save_gains_button.on_click(partial(self._save, "gains"))
        self.save_report_button.on_click(partial(self._save, "report"))
        self.save_export_button.on_click(partial(self._save, "export"))
        self.save_text = Div(text="", name="save_text", width=400)

        controls = column(
            Div(text="<b>Spec</b>"),
            self.form,
            self.speed,
            self.zeta,
            self.overshoot,
            self.rate,
            row(self.scenario, self.start),
            Div(text="<b>Uncertainty box and loads</b>"),
            *[row(*list(self.box.values())[i : i + 2]) for i in range(0, len(self.box), 2)],
            row(self.voltage),
            self.message,
            self.fastest,
            self.fastest_text,
            Div(text="<b>Save</b>"),
            self.folder,
            row(self.save_gains_button, self.save_report_button, self.save_export_button),
            self.save_text,
            width=420,
        )
        views = column(
            self.verdict,
            self.command,
            self.detail,
            self.status,
            self.timing,
            row(volts, splane, zplane),
            self.loops,
            self.runs_title,
            self.run_scenario,
            row(error_plot, volt_plot, ratio_plot),
            self.firmware,
        )
        for model in (
            self.speed,
            self.zeta,
            self.overshoot,
            self.rate,
            self.voltage,
            self.folder,
            self.save_gains_button,
            self.save_report_button,
            self.save_export_button,
            self.fastest,
            *self.box.values(),
        ):
            model.css_classes = [f"omni-{model.name}"]
        self.document.title = "omni-toolbox: live design"
        self.document.add_root(row(controls, views))

    def _speed_title(self, inputs: LiveInputs) -> str:
        spec: Any = speed_spec(inputs.form, inputs.level, inputs.shape)
        if inputs.form == "poles":
            return f"omega_n = {spec.omega_n:g} rad/s"
        return f"settling time = {spec.settling_time:g} s"

    # -- reading the controls --------------------------------------------------------------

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


def _options(values: Any) -> Any:
    """A Select's options (Bokeh's property type is narrower than a list of str)."""
    return list(values)


def _poles(per_axis: list[Any]) -> dict[str, list[Any]]:
    re: list[float] = []
    im: list[float] = []
    axis: list[str] = []
    colour: list[str] = []
    for index, poles in enumerate(per_axis):
        for pole in poles:
            value = complex(*pole) if isinstance(pole, list | tuple) else complex(pole)
            re.append(value.real)
            im.append(value.imag)
            axis.append(_AXES[index])
            colour.append(_COLOURS[index])
    return {"re": re, "im": im, "axis": axis, "colour": colour}


def _number(value: Any, digits: int = 4) -> str:
    if value is None:
        return "inf"
    return f"{float(value):.{digits}g}"


def _loops_table(data: dict[str, Any]) -> str:
    """Margins of the PD loop (python-control) and the PID gains, per axis."""
    pid = data["pid"]
    equivalent = data["equivalent_pid"]
    head = (
        "<tr><th>axis</th><th>Kp</th><th>Kd</th><th>phase margin (deg)</th>"
        "<th>sampled</th><th>gain margin, sampled</th><th>crossover (rad/s)</th>"
        "<th>PID kp, ki, kd</th><th>equivalent PID kp, ki, kd</th></tr>"
    )
    rows = []
    for i, axis in enumerate(_AXES):
        rows.append(
            f"<tr><td>{axis}</td><td>{_number(data['kp'][i])}</td><td>{_number(data['kd'][i])}</td>"
            f"<td>{_number(data['phase_margin_deg'][i])}</td>"
            f"<td>{_number(data['phase_margin_discrete_deg'][i])}</td>"
            f"<td>{_number(data['gain_margin_discrete'][i])}</td>"
            f"<td>{_number(data['crossover'][i])}</td>"
            f"<td>{_number(pid['kp'][i])}, {_number(pid['ki'][i])}, {_number(pid['kd'][i])}</td>"
            f"<td>{_number(equivalent['kp'][i])}, {_number(equivalent['ki'][i])}, "
            f"{_number(equivalent['kd'][i])}</td></tr>"
        )
    return (
        "<b>Loops</b> (the PD loop (K_d s + K_p)/s^2, continuous and sampled with one sample of "
        "delay; the comparison PID of eq. (36) and the ISMC's equivalent PID inside its "
        f"boundary layer)<table>{head}{''.join(rows)}</table>"
    )
