"""What one export is (:class:`ApiSpec`) and the text pieces every generated file shares.

The numbers come from the robot and gains, the array orders from
:mod:`omni_toolbox.conventions` and the law from
:mod:`omni_toolbox.codegen.generate` (CasADi).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from omni_toolbox import controllers, laws
from omni_toolbox.codegen.generate import ExportKind, GeneratedCode, Real
from omni_toolbox.conventions import AXES
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

__all__ = [
    "BOUNDARY_LAYER_LIMIT",
    "LAW_TITLE",
    "PARAMETER_LOWER_BOUNDS",
    "PARAMETER_UNITS",
    "SAMPLE_TIME_RANGE",
    "STATUS_CODES",
    "UNUSED_PARAMETERS",
    "ApiSpec",
    "comment_block",
    "provenance",
    "real_literal",
]

STATUS_CODES: Final = {
    "OK": (0, "success"),
    "ERR_INPUT": (
        1,
        "an input is NaN or +-Inf, or a heading is out of range: voltages (and s) 0, state"
        " unchanged",
    ),
    "ERR_NUMERIC": (
        2,
        "finite inputs so large that the result is not finite: voltages (and s) 0, state unchanged",
    ),
    "ERR_PARAMETER": (
        3,
        "a parameter is non-finite or out of range: set_parameters leaves the state unchanged;"
        " reset marks it, and step then writes 0 V until set_parameters succeeds or a reset"
        " accepts p",
    ),
}
"""``<MACRO>_<name>`` status macros of the C API: name -> (value, meaning)."""

PARAMETER_LOWER_BOUNDS: Final = {
    **{f"{g}_{a}": ">= 0" if g in ("rho", "phi") else "> 0" for g in laws.GAIN_NAMES for a in AXES},
    **{name: ">= 0" if name == "damping_gain" else "> 0" for name in laws.MODEL_NAMES},
}
"""What ``<api>_set_parameters`` accepts for each element of ``p`` (all must be finite).

The ranges of :class:`~omni_toolbox.gains.AxisGains` and
:class:`~omni_toolbox.params.RobotParams`: ``rho``, ``Phi`` (0 is the ``sgn``
of eq. (50)) and the damping gain may be 0, everything else must be positive.
"""

UNUSED_PARAMETERS: Final = {
    info.name: frozenset(f"{g}_{a}" for g in laws.GAIN_NAMES if g not in info.gains for a in AXES)
    for info in controllers.CONTROLLERS.values()
}
"""Elements of ``p`` a law does not read (the registry's ``gains`` say which it does): they
keep the documented vector layout, and the setter only requires them finite."""

PARAMETER_UNITS: Final = {
    **{f"kp_{a}": "1/s^2" for a in AXES},
    **{f"kd_{a}": "1/s" for a in AXES},
    **{f"rho_{a}": "m/s^2" if a != "theta" else "rad/s^2" for a in AXES},
    **{f"phi_{a}": "m/s" if a != "theta" else "rad/s" for a in AXES},
    **{f"kp_pid_{a}": "1/s^2" for a in AXES},
    **{f"ki_pid_{a}": "1/s^3" for a in AXES},
    **{f"kd_pid_{a}": "1/s" for a in AXES},
    **{f"lambda_{a}": "1/s" for a in AXES},
    "mass": "kg",
    "inertia": "kg m^2",
    "body_radius": "m",
    "force_gain": "N/V",
    "damping_gain": "N s/m",
    "voltage_limit": "V",
    "sample_time": "s",
}
"""SI unit of each element of ``p``, as the header lists them."""

SAMPLE_TIME_RANGE: Final = (1e-6, 0.1)
"""``T_s`` (s) the setter accepts: 1 us to 100 ms, the digital-control range the law's
discrete integral and boundary-layer rule are meant for."""

BOUNDARY_LAYER_LIMIT: Final = 1.0
"""``T_s rho / Phi`` must be below this for ``Phi > 0``: the stability rule of the
boundary layer with one sample of delay (:data:`omni_toolbox.gains.DEFAULT_KAPPA`)."""

LAW_TITLE: Final = {info.name: info.title for info in controllers.CONTROLLERS.values()}
"""One line per controller for the generated files (the registry's ``title``)."""


@dataclass(frozen=True)
class ApiSpec:
    """Everything the templates need to know about one export."""

    kind: ExportKind
    prefix: str
    real: Real
    parametric: bool
    robot: RobotParams
    gains: Gains
    robot_source: str
    gains_source: str
    tool_version: str
    casadi_version: str
    code: GeneratedCode

    @property
    def api(self) -> str:
        """``<prefix>_<kind>``: the stem of every exported name."""
        return f"{self.prefix}_{self.kind}"

    @property
    def info(self) -> controllers.ControllerInfo:
        """The registry entry of the exported controller."""
        return controllers.controller(self.kind)

    @property
    def macro(self) -> str:
        """Upper-case stem of the header's macros."""
        return self.api.upper()

    @property
    def n_wheels(self) -> int:
        """Number of wheel voltages."""
        return self.robot.n_wheels

    @property
    def n_state(self) -> int:
        """Size of the controller state ``x``."""
        return laws.state_size(self.kind)

    def status(self, name: str) -> str:
        """The C macro of status ``name`` (a key of :data:`STATUS_CODES`)."""
        return f"{self.macro}_{name}"


def real_literal(value: float, real: Real) -> str:
    """``value`` as a C literal of type ``real`` (17 significant digits for double)."""
    text = repr(float(value))
    if "e" not in text and "." not in text and "inf" not in text:
        text += ".0"
    return text + ("f" if real == "float" else "")


def comment_block(lines: list[str]) -> str:
    """``lines`` as one C block comment."""
    return "/*\n" + "".join(f" * {line}".rstrip() + "\n" for line in lines) + " */\n"


def provenance(spec: ApiSpec, filename: str) -> list[str]:
    """The opening lines of every generated file: generated, by what, from what."""
    return [
        f"{filename}: GENERATED FILE, do not edit. Regenerate with `omni-toolbox export`.",
        "",
        f"Generated by omni-toolbox {spec.tool_version} with CasADi {spec.casadi_version}"
        " (casadi.CodeGenerator)",
        "from the CasADi SX law of omni_toolbox.laws, the definition the Python",
        "controllers and simulator evaluate. Inputs:",
        f"  controller : {spec.kind} ({LAW_TITLE[spec.kind]})",
        f"               of {spec.info.reference}",
        f"  gains      : {spec.gains_source}",
        f"  robot      : {spec.robot_source}",
        f"  real type  : {spec.real}",
        "  parameters : "
        + ("passed at run time in st->p" if spec.parametric else "baked in as constants"),
    ]
