"""The registry of controllers: what each one is, reads, stores and can do.

This module is the one list of the toolbox's controllers. Everything that
lists controllers or asks what one can do reads it: the controller classes of
:mod:`omni_toolbox.control`, the simulator, both C exports, the command line's
choices, the robustness campaign, the design report and the plots. The math is
not here: each controller's law is one builder in
:mod:`omni_toolbox.laws.expressions` (a test checks the two agree).

Controllers (``name``: law)
---------------------------
* ``ismc``: integral sliding mode control of the paper, eqs. (47)-(52):
  ``s = e' + K_d e + K_p int e - s0``, ``U = -K_p e - K_d e' - rho sat(s / Phi)``.
* ``pid``: PID with exact linearisation, eqs. (36)-(37):
  ``U = -K_p e - K_d e' - K_i int e``; its ``s`` output is ``int e``.
* ``smc``: classical sliding mode, ``s = e' + lambda e``,
  ``U = -lambda e' - rho sat(s / Phi)``; it has a reaching phase.
* ``sta``: Levant's super-twisting algorithm on the ISMC's sliding variable
  (A. Levant, "Sliding order and sliding accuracy in sliding mode control",
  Int. J. Control 58(6), 1993; gains as in Y. Shtessel et al., *Sliding Mode
  Control and Observation*, 2014, sec. 4.3): ``U = -K_p e - K_d e' + U_1`` with
  ``U_1 = -k_1 |s|^(1/2) sgn(s) + v``, ``v' = -k_2 sgn(s)``; ``k_1, k_2`` follow from
  ``rho`` and ``K_p`` by Levant's rule (``omni_toolbox.laws.levant_gains``). In continuous
  time ``U`` is continuous (``v`` is an integral); sampled, it still switches at ``s = 0``.

Capabilities
------------
``sliding``
    ``s`` is a sliding variable (a boundary layer or a surface to reach), not an
    integral of the error: the report and the plots show ``|s|`` against ``Phi``
    only for these.
``exportable``
    ``omni-toolbox export`` writes its law to C (double or float).
``fixed_point``
    the fixed-point export (``--real fixed``) supports it.
``certifiable``
    ``tune``'s certificate (``design.certificate``) is a proof about this law.
``boundary_layer`` (derived: the law reads ``phi``)
    its ``s`` has the boundary layer ``Phi`` of eq. (52), so ``|s| / Phi`` and the
    rule ``T_s rho / Phi < 1`` apply.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields
from typing import Final, Literal

from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import ParameterError

__all__ = [
    "BASELINE",
    "CONTROLLERS",
    "ISMC",
    "PID",
    "SMC",
    "STA",
    "ControllerInfo",
    "ControllerName",
    "controller",
    "names",
]

ControllerName = Literal["ismc", "pid", "smc", "sta"]
"""The name of a controller: a key of :data:`CONTROLLERS`."""

_PAPER: Final = "Kao, Chiou and Ho, ASCC 2011"
_INT_E: Final = ("int_e", tuple(f"int_e_{a}" for a in AXES))
_S0: Final = ("s0", tuple(f"s0_{a}" for a in AXES))
_V: Final = ("v", tuple(f"v_{a}" for a in AXES))


@dataclass(frozen=True)
class ControllerInfo:
    """One controller of the registry (module docstring).

    Attributes
    ----------
    name : str
        The key: what ``--controller`` takes and what files and exports are named by.
    label : str
        Its name in figures and tables.
    title : str
        One line for generated files: the law and its equations.
    reference : str
        Where the law comes from.
    line_style : str
        Matplotlib line style of its curves.
    state : tuple of (field, element names)
        The controller state ``x``, in order: each field with its per-axis elements.
    gains : tuple of str
        The per-axis gains of the law parameters ``p`` it reads; it ignores the rest.
    s_meaning : str
        What its ``s`` output is, with units.
    gain_rule : str
        How gains the law derives from those it reads follow from them ("" if none).
    reset : str
        What a reset establishes.
    sliding, exportable, fixed_point, certifiable : bool
        Capabilities (module docstring).
    """

    name: ControllerName
    label: str
    title: str
    reference: str
    line_style: str
    state: tuple[tuple[str, tuple[str, ...]], ...]
    gains: tuple[str, ...]
    s_meaning: str
    gain_rule: str
    reset: str
    sliding: bool
    exportable: bool
    fixed_point: bool
    certifiable: bool

    @property
    def boundary_layer(self) -> bool:
        """Whether the law has the boundary layer ``Phi`` of eq. (52) (it reads ``phi``)."""
        return "phi" in self.gains

    @property
    def fields(self) -> tuple[str, ...]:
        """The fields of the controller state, in order (``int_e``, ``s0``, ``v``)."""
        return tuple(name for name, _ in self.state)

    @property
    def state_names(self) -> tuple[str, ...]:
        """The elements of the controller state ``x``, in order."""
        return tuple(name for _, elements in self.state for name in elements)


ISMC: Final = ControllerInfo(
    name="ismc",
    label="ISMC",
    title="integral sliding mode control, eqs. (35), (47)-(52)",
    reference=_PAPER,
    line_style="-",
    state=(_INT_E, _S0),
    gains=("kp", "kd", "rho", "phi"),
    s_meaning="the integral sliding variable of eq. (49), m/s, m/s, rad/s",
    gain_rule="",
    reset="s = 0 (eq. (22))",
    sliding=True,
    exportable=True,
    fixed_point=True,
    certifiable=True,
)
PID: Final = ControllerInfo(
    name="pid",
    label="PID",
    title="PID with exact linearisation, eqs. (35)-(37)",
    reference=_PAPER,
    line_style="--",
    state=(_INT_E,),
    gains=("kp_pid", "ki_pid", "kd_pid"),
    s_meaning="the integral of the error, int e (eq. (36)), m s, m s, rad s",
    gain_rule="",
    reset="int e = 0",
    sliding=False,
    exportable=True,
    fixed_point=True,
    certifiable=False,
)
SMC: Final = ControllerInfo(
    name="smc",
    label="SMC",
    title="classical sliding mode control, s = e' + lambda e, with eq. (35)",
    reference="V. I. Utkin, Sliding Modes in Control and Optimization, Springer, 1992",
    line_style="-.",
    state=(),
    gains=("rho", "phi", "lambda"),
    s_meaning="the sliding variable e' + lambda e, m/s, m/s, rad/s",
    gain_rule="lambda = sqrt(kp) unless given (omni_toolbox.laws.smc_lambda_default)",
    reset="nothing (no state; s(0) = e'(0) + lambda e(0) is reached)",
    sliding=True,
    exportable=False,
    fixed_point=False,
    certifiable=False,
)
STA: Final = ControllerInfo(
    name="sta",
    label="STA",
    title="super-twisting sliding mode on the sliding variable of eq. (49), with eq. (35)",
    reference="A. Levant, Int. J. Control 58(6), 1993, on the surface of " + _PAPER,
    line_style=":",
    state=(_INT_E, _S0, _V),
    gains=("kp", "kd", "rho"),
    s_meaning="the integral sliding variable of eq. (49), m/s, m/s, rad/s",
    gain_rule=(
        "k1 = 1.5 sqrt(L), k2 = 1.1 L with L = rho sqrt(kp), per axis (Levant's rule,"
        " omni_toolbox.laws.levant_gains)"
    ),
    reset="s = 0 (eq. (22)), v = 0",
    sliding=True,
    exportable=True,
    fixed_point=False,
    certifiable=False,
)

CONTROLLERS: Final = {info.name: info for info in (ISMC, PID, SMC, STA)}
"""Every controller, by name, in the order the tool lists them."""

BASELINE: Final = PID
"""The controller the paper compares ISMC against (the design report's baseline)."""

_CAPABILITIES: Final = frozenset(
    {"boundary_layer", *(f.name for f in fields(ControllerInfo) if f.type in ("bool", bool))}
)


def controller(name: str) -> ControllerInfo:
    """The registry entry of ``name``.

    Raises
    ------
    ParameterError
        If ``name`` is not a controller, naming the ones there are.
    """
    if name not in CONTROLLERS:
        raise ParameterError(f"controller must be one of {', '.join(CONTROLLERS)}, got {name!r}")
    return CONTROLLERS[name]


def names(**capabilities: bool) -> tuple[ControllerName, ...]:
    """The names of the controllers with the given capabilities, in registry order.

    ``names()`` is every controller; ``names(exportable=True)`` those the C export
    writes; ``names(exportable=True, fixed_point=True)`` those of ``--real fixed``.

    Raises
    ------
    ParameterError
        For a keyword that is not a capability of :class:`ControllerInfo`.
    """
    unknown = set(capabilities) - _CAPABILITIES
    if unknown:
        raise ParameterError(
            f"unknown controller capability {sorted(unknown)[0]!r}; expected one of "
            f"{', '.join(sorted(_CAPABILITIES))}"
        )
    return tuple(info.name for info in _matching(capabilities))


def _matching(capabilities: dict[str, bool]) -> Iterator[ControllerInfo]:
    for info in CONTROLLERS.values():
        if all(getattr(info, key) == value for key, value in capabilities.items()):
            yield info
