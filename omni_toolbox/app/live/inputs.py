"""What the page's controls set: :class:`LiveInputs`, its field checks, its ``tune`` command.

The speed slider moves on the grid of ``design.search`` (``tune --fastest``):
``omega_n = START * RESOLUTION^level`` (``zeta`` kept), or the settling time of that
speed (overshoot kept), rounded to 4 significant digits so that the command the page
shows (``omni-toolbox tune --omega-n 4.716 ...``) designs exactly what the page shows.
"""

from __future__ import annotations

import dataclasses
import math
import shlex
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from design.search import RESOLUTION, START
from design.specs import PDSpec, PoleSpec, TransientSpec, pd_gains
from omni_toolbox.exceptions import OmniToolboxError
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import RELATIVE_PARAMETERS, UncertaintySpec

__all__ = [
    "BOX_FIELDS",
    "FORMS",
    "LEVELS",
    "SCENARIO_CHOICES",
    "STARTS",
    "FieldError",
    "LiveInputs",
    "level_of",
    "parse_box",
    "parse_voltage",
    "speed_spec",
]

FORMS = ("poles", "transient")
"""The two spec forms of the page: ``--omega-n/--zeta`` and ``--settling-time/--overshoot``."""

LEVELS = (-14, 30)
"""Speed slider range, grid levels: ``omega_n`` from 0.53 to 34.9 rad/s."""

SCENARIO_CHOICES: dict[str, tuple[str, ...]] = {
    "line and circle": ("line", "circle"),
    "line": ("line",),
    "circle": ("circle",),
}
"""The design scenarios the page offers (``tune --scenario``), by their label."""

STARTS = ("step", "shaped")
"""``tune --start``: the reference from ``t = 0``, or joined from the initial pose at rest."""

BOX_FIELDS: dict[str, str] = {
    **{name: f"{name.replace('_', ' ')} (relative, +-)" for name in RELATIVE_PARAMETERS},
    "force": "load force (N)",
    "torque": "load torque (N m)",
}
"""The uncertainty box's fields, with their labels on the page."""

_TEMPLATE_SETTLING = 1.0
"""The settling time of the transient template; only its overshoot is kept (``design.search``)."""


class FieldError(OmniToolboxError, ValueError):
    """A typed field of the page holds a bad value; ``field`` names it."""

    def __init__(self, field_name: str, message: str) -> None:
        super().__init__(message)
        self.field = field_name


def _rounded(value: float) -> float:
    return float(f"{value:.4g}")


def speed_spec(form: str, level: int, shape: float) -> PDSpec:
    """The spec at speed grid ``level`` of ``form`` with ``shape`` (zeta or overshoot, %)."""
    speed = START * RESOLUTION**level
    if form == "poles":
        return PoleSpec(omega_n=_rounded(speed), zeta=float(shape))
    template = TransientSpec(settling_time=_TEMPLATE_SETTLING, overshoot=float(shape))
    kp, _ = pd_gains(template)
    scale = template.settling_time * math.sqrt(kp)  # as design.search does
    return TransientSpec(settling_time=_rounded(scale / speed), overshoot=float(shape))


def level_of(spec: PDSpec) -> int:
    """The nearest speed grid level of ``spec`` (what :func:`design.search.fastest` found)."""
    if isinstance(spec, PoleSpec):
        speed = spec.omega_n
    else:
        assert isinstance(spec, TransientSpec)
        template = TransientSpec(settling_time=_TEMPLATE_SETTLING, overshoot=spec.overshoot)
        kp, _ = pd_gains(template)
        speed = template.settling_time * math.sqrt(kp) / spec.settling_time
    return round(math.log(speed / START) / math.log(RESOLUTION))


def parse_box(texts: Mapping[str, str]) -> UncertaintySpec:
    """The uncertainty box from the page's fields (:data:`BOX_FIELDS`), or :class:`FieldError`."""
    values: dict[str, float] = {}
    for name, label in BOX_FIELDS.items():
        text = str(texts.get(name, "")).strip()
        if not text:
            raise FieldError(name, f"{label}: empty; expected a number")
        try:
            values[name] = float(text)
        except ValueError:
            raise FieldError(name, f"{label}: {text!r} is not a number") from None
        relative = name in RELATIVE_PARAMETERS
        value = values[name]
        if relative and not (math.isfinite(value) and 0.0 <= value < 1.0):
            raise FieldError(
                name, f"{label}: {text} is outside [0, 1) (a relative error: 0.2 for +-20 %)"
            )
        if not relative and not (math.isfinite(value) and value >= 0.0):
            raise FieldError(name, f"{label}: {text}; expected a finite bound >= 0")
    return UncertaintySpec(**values)


def parse_voltage(text: str) -> float:
    """The voltage limit typed on the page, V, or :class:`FieldError`."""
    stripped = str(text).strip()
    try:
        value = float(stripped)
    except ValueError:
        raise FieldError(
            "voltage_limit", f"voltage limit: {stripped!r} is not a number (V)"
        ) from None
    if not (math.isfinite(value) and value > 0.0):
        raise FieldError("voltage_limit", f"voltage limit: {stripped}; expected a number > 0 V")
    return value


@dataclass(frozen=True)
class LiveInputs:
    """One design as the page's controls set it; hashable: the key of the caches.

    ``robot_file`` and ``uncertainty_file`` are where the robot and the box came from
    (the command line's ``--robot``, ``--uncertainty``); they are not part of the key.
    """

    robot: RobotParams
    uncertainty: UncertaintySpec
    form: str = "poles"
    level: int = 9
    shape: float = 1.0
    sample_rate: float = 1000.0
    scenarios: tuple[str, ...] = ("line", "circle")
    start: str = "step"
    robot_file: str | None = field(default=None, compare=False)
    uncertainty_file: str | None = field(default=None, compare=False)
    robot_as_given: RobotParams | None = field(default=None, compare=False)
    uncertainty_as_given: UncertaintySpec | None = field(default=None, compare=False)

    @property
    def spec(self) -> PDSpec:
        """The PD spec of the speed level and shape."""
        return speed_spec(self.form, self.level, self.shape)

    @property
    def template(self) -> PDSpec:
        """The spec form and shape alone, for ``design.search.fastest``."""
        return self.spec

    def tune_options(self) -> dict[str, Any]:
        """The keyword arguments of ``design.tune.tune`` that ``omni-toolbox tune`` passes."""
        options: dict[str, Any] = dict(
            robot=self.robot,
            uncertainty=self.uncertainty,
            sample_time=1.0 / self.sample_rate,
            error_bound=None,
            bound="auto",
            velocity_envelope=None,
            scenarios=self.scenarios,
            start=self.start,
            join_time=None,
        )
        return options

    def replace(self, **changes: Any) -> LiveInputs:
        """A copy with ``changes``."""
        return dataclasses.replace(self, **changes)

    @property
    def robot_edited(self) -> bool:
        """Whether the page changed the robot given (its voltage limit)."""
        given = self.robot_as_given or RobotParams.default()
        return self.robot != given

    @property
    def uncertainty_edited(self) -> bool:
        """Whether the page changed the box given."""
        given = self.uncertainty_as_given or UncertaintySpec.default()
        return self.uncertainty != given

    def spec_arguments(self) -> list[str]:
        """The spec options of the command (``--omega-n 4.716 --zeta 1``)."""
        spec = self.spec
        if isinstance(spec, PoleSpec):
            return ["--omega-n", f"{spec.omega_n:g}", "--zeta", f"{spec.zeta:g}"]
        assert isinstance(spec, TransientSpec)
        return ["--settling-time", f"{spec.settling_time:g}", "--overshoot", f"{spec.overshoot:g}"]

    def tune_arguments(
        self, *, robot_file: str | None = None, uncertainty_file: str | None = None
    ) -> list[str]:
        """The arguments of ``omni-toolbox tune`` that design what the page shows.

        ``robot_file``, ``uncertainty_file``: files holding the robot and box as edited
        (default the ones given on the command line, or none for the built-in ones).
        """
        arguments = self.spec_arguments()
        arguments += ["--sample-rate", f"{self.sample_rate:g}"]
        for name in self.scenarios:
            arguments += ["--scenario", name]
        if self.start != "step":
            arguments += ["--start", self.start]
        robot = robot_file or self.robot_file
        box = uncertainty_file or self.uncertainty_file
        if robot is not None:
            arguments += ["--robot", robot]
        if box is not None:
            arguments += ["--uncertainty", box]
        return arguments

    def command(self) -> str:
        """The ``omni-toolbox tune`` command line of this design, as the page shows it."""
        robot = "robot.toml" if self.robot_edited else None
        box = "uncertainty.toml" if self.uncertainty_edited else None
        words = [
            "omni-toolbox",
            "tune",
            *self.tune_arguments(robot_file=robot, uncertainty_file=box),
        ]
        return shlex.join(words)
