"""The widgets and figures of the live page; :class:`.page.LivePage` adds what they do.

:class:`PageLayout` builds every control and view once per tab; the callbacks it wires
(``_changed``, ``_form_changed``, ``_fastest``, ``_save``, ``_request_runs``) are
:class:`~.page.LivePage`'s.
"""

from __future__ import annotations

import math
import time
from functools import partial
from typing import Any

import numpy as np
from bokeh.document import Document
from bokeh.layouts import column, row
from bokeh.models import ColumnDataSource
from bokeh.models.annotations import Span
from bokeh.models.widgets import Button, Div, RadioButtonGroup, Select, Slider, TextInput

from omni_toolbox.app.live.inputs import (
    BOX_FIELDS,
    FORMS,
    LEVELS,
    SCENARIO_CHOICES,
    STARTS,
    LiveInputs,
    speed_spec,
)
from omni_toolbox.app.live.views import new_figure as _figure
from omni_toolbox.app.live.views import options_list as _options

__all__ = ["OVERSHOOT", "RATE", "ZETA", "PageLayout"]

ZETA = (0.4, 2.0, 0.05)
"""The zeta slider: low, high, step."""
OVERSHOOT = (1.0, 30.0, 1.0)
"""The overshoot slider, %: low, high, step."""
RATE = (200.0, 5000.0, 100.0)
"""The sample-rate slider, Hz: low, high, step."""


class PageLayout:
    """The controls and views of one tab, built by :meth:`_build` (module docstring)."""

    document: Document

    def _changed(self, attr: str, old: Any, new: Any) -> None:
        raise NotImplementedError  # LivePage's

    def _form_changed(self, attr: str, old: Any, new: Any) -> None:
        raise NotImplementedError  # LivePage's

    def _fastest(self) -> None:
        raise NotImplementedError  # LivePage's

    def _save(self, kind: str) -> None:
        raise NotImplementedError  # LivePage's

    def _request_runs(self) -> None:
        raise NotImplementedError  # LivePage's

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
            start=ZETA[0], end=ZETA[1], step=ZETA[2], value=zeta, title="zeta", name="zeta"
        )
        self.overshoot = Slider(
            start=OVERSHOOT[0],
            end=OVERSHOOT[1],
            step=OVERSHOOT[2],
            value=overshoot,
            title="overshoot (%)",
            name="overshoot",
        )
        self.zeta.visible = initial.form == "poles"
        self.overshoot.visible = initial.form == "transient"
        self.rate = Slider(
            start=RATE[0],
            end=RATE[1],
            step=RATE[2],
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
